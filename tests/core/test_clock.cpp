#include <gtest/gtest.h>

#include "tn/core/clock.hpp"
#include <pthread.h>
#include <sched.h>

#include "tn/core/realtime.hpp"

namespace {

TEST(Clock, ConversionsAndManualClock) {
  EXPECT_EQ(tn::s_to_ns(1.5), 1'500'000'000);
  EXPECT_EQ(tn::s_to_ns(-0.25), -250'000'000);
  EXPECT_DOUBLE_EQ(tn::ns_to_s(2'000'000'000), 2.0);
  tn::ManualClock c(100);
  const tn::Clock& base = c;
  EXPECT_EQ(base.now(), 100);
  c.advance(50);
  EXPECT_EQ(base.now(), 150);
  c.set(7);
  EXPECT_EQ(base.now(), 7);
}

TEST(Clock, SteadyIsMonotonic) {
  tn::SteadyClock s;
  const tn::TimeNs a = s.now();
  const tn::TimeNs b = s.now();
  EXPECT_LE(a, b);
}

TEST(Realtime, AppliedOrRefusedAsReported) {
  tn::RealtimeOptions off;
  EXPECT_FALSE(tn::apply_realtime(off, "test").fifo);
  int policy = -1;
  sched_param sp{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &sp), 0);
  EXPECT_EQ(policy, SCHED_OTHER);  // disabled: untouched

  // Granted (root, RLIMIT_RTPRIO) or refused (unprivileged, container): the result must say which.
  tn::RealtimeOptions on;
  on.enabled = true;
  on.priority = 1;
  const auto r = tn::apply_realtime(on, "test");
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &sp), 0);
  EXPECT_EQ(r.fifo, policy == SCHED_FIFO);
  if (r.fifo) {
    EXPECT_EQ(sp.sched_priority, 1);
  }
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

}  // namespace
