#include "tn/core/clock.hpp"

#include <time.h>

namespace tn {
namespace {
TimeNs read(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}
}  // namespace

TimeNs SystemClock::now() const { return read(CLOCK_REALTIME); }
TimeNs SteadyClock::now() const { return read(CLOCK_MONOTONIC); }

Stopwatch::Stopwatch() : start_(read(CLOCK_MONOTONIC)) {}
double Stopwatch::elapsed_s() const { return ns_to_s(read(CLOCK_MONOTONIC) - start_); }
void Stopwatch::reset() { start_ = read(CLOCK_MONOTONIC); }

}  // namespace tn
