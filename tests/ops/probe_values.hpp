#pragma once
// The values the ops probe publisher writes into sample `seq` of tn_test::SpyProbe, shared by
// the publisher and the tests that check what `tn spy echo` printed.
#include <cstdint>
#include <string>
#include <vector>

namespace tn::ops {

struct ProbeValues {
  std::uint64_t seq = 0;
  std::uint8_t raw = 0;
  std::int16_t small = 0;
  std::uint16_t usmall = 0;
  std::int32_t counter = 0;
  std::uint32_t big = 0;
  std::int64_t wide = 0;
  std::uint64_t uwide = 0;
  float ratio = 0;
  double value = 0;
  bool odd = false;
  char letter = 'A';
  std::string label;
  double samples[3] = {0, 0, 0};
  std::vector<std::int32_t> history;
  std::vector<double> readings;
};

inline ProbeValues probe_values(std::uint64_t seq) {
  ProbeValues v;
  const auto s = static_cast<std::int64_t>(seq);
  v.seq = seq;
  v.raw = static_cast<std::uint8_t>(seq % 256);
  v.small = static_cast<std::int16_t>(-s);
  v.usmall = static_cast<std::uint16_t>(3 * seq);
  v.counter = static_cast<std::int32_t>(-7 * s);
  v.big = 4000000000u;
  v.wide = -1234567890123456789LL + s;
  v.uwide = 18446744073709551615ULL - seq;
  v.ratio = 0.5f + static_cast<float>(seq);
  v.value = 1.0 / 3.0 + static_cast<double>(seq);
  v.odd = seq % 2 == 1;
  v.letter = static_cast<char>('A' + seq % 26);
  v.label = "probe \"" + std::to_string(seq) + "\"\n\t";
  v.samples[0] = static_cast<double>(seq);
  v.samples[1] = -static_cast<double>(seq);
  v.samples[2] = 1e-300;
  v.history = {static_cast<std::int32_t>(s), static_cast<std::int32_t>(s + 1), static_cast<std::int32_t>(s + 2)};
  v.readings.assign(seq % 5, static_cast<double>(seq) / 4.0);
  return v;
}

}  // namespace tn::ops
