// ops_probe_pub: publishes tn_test::SpyProbe (tests/ops/idl/SpyProbe.idl, a type `tn` is not
// compiled against) through tn::transport, for the `tn spy` tests.
//   ops_probe_pub --topic T [--rate-hz R (10)] [--count N (0: until SIGTERM)] [--qos state|sensor (state)]
//                 [--profile FILE] [--domain D]
// Sample k carries tn::ops::probe_values(k). Exit 0 after N samples or SIGTERM, 2 on bad input.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "../common/flag_pairs.hpp"
#include "probe_values.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn_test/SpyProbePubSubTypes.h"
#include "tn_test/SpyProbeTypeObject.h"

namespace {

eprosima::fastdds::dds::TopicDataType* make_probe_type() { return new tn_test::SpyProbePubSubType(); }

int bad(const std::string& msg) {
  std::fprintf(stderr, "ops_probe_pub: %s\n", msg.c_str());
  return 2;
}

void fill(std::uint64_t k, tn_test::SpyProbe& m) {
  const tn::ops::ProbeValues v = tn::ops::probe_values(k);
  m.seq(v.seq);
  m.raw(v.raw);
  m.small(v.small);
  m.usmall(v.usmall);
  m.counter(v.counter);
  m.big(v.big);
  m.wide(v.wide);
  m.uwide(v.uwide);
  m.ratio(v.ratio);
  m.value(v.value);
  m.odd(v.odd);
  m.letter(v.letter);
  m.label(v.label);
  for (int i = 0; i < 3; ++i) m.samples()[i] = v.samples[i];
  m.history(v.history);
  m.readings(v.readings);
}

}  // namespace

int main(int argc, char** argv) {
  std::string topic, qos = "state";
  double rate_hz = 10;
  long count = 0;
  tn::transport::ParticipantOptions po;
  po.name = "ops-probe-pub";
  const std::string flags = tn::test::parse_flag_pairs(argc, argv, po, [&](const std::string& a, const std::string& v) {
    if (a == "--topic")
      topic = v;
    else if (a == "--rate-hz")
      rate_hz = std::atof(v.c_str());
    else if (a == "--count")
      count = std::atol(v.c_str());
    else if (a == "--qos")
      qos = v;
    else
      return false;
    return true;
  });
  if (!flags.empty()) return bad(flags);
  if (topic.empty()) return bad("--topic is required");
  if (!(rate_hz > 0 && rate_hz <= 10000)) return bad("--rate-hz must be in (0, 10000]");
  if (qos != "state" && qos != "sensor") return bad("--qos must be state or sensor");

  auto stop = tn::transport::ShutdownFlag::install();
  if (!stop) return bad(stop.status().message());
  registerSpyProbeTypes();  // the TypeObject announced in discovery
  auto dp = tn::transport::Participant::create(po);
  if (!dp) return bad(dp.status().message());
  tn::transport::detail::EndpointSpec spec{
      topic, "tn_test::SpyProbe", &make_probe_type,
      qos == "state" ? tn::transport::QosClass::kState : tn::transport::QosClass::kSensor};
  auto writer = tn::transport::detail::WriterCore::create(*dp, spec);
  if (!writer) return bad(writer.status().message());

  const auto period =
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  tn_test::SpyProbe msg;
  std::uint64_t k = 0;
  while (!(*stop)->requested() && (count == 0 || static_cast<long>(k) < count)) {
    fill(k, msg);
    if (auto s = (*writer)->write(&msg); !s.ok()) std::fprintf(stderr, "ops_probe_pub: %s\n", s.message().c_str());
    ++k;
    next += period;
    std::this_thread::sleep_until(next);
  }
  std::printf("PROBE {\"published\": %llu}\n", static_cast<unsigned long long>(k));
  return 0;
}
