// The fault schedule of `tn fly --fault`: what parses, and errors that name the entry and the field.
#include <gtest/gtest.h>

#include "tn/sitl/faults.hpp"

namespace {

using tn::sitl::FaultAction;
using tn::sitl::parse_fault_schedule;

TEST(FaultSchedule, ParsesEveryField) {
  auto s = parse_fault_schedule("kill:tn-planner@2x10/1.5,stall:tn-mapper@4,term:tn-tracker@3.5+0.5x2");
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_EQ(s->size(), 3u);
  const auto& k = (*s)[0];
  EXPECT_EQ(k.action, FaultAction::kKill);
  EXPECT_EQ(k.daemon, "tn-planner");
  EXPECT_DOUBLE_EQ(k.t_s, 2.0);
  EXPECT_EQ(k.count, 10);
  EXPECT_DOUBLE_EQ(k.period_s, 1.5);
  EXPECT_DOUBLE_EQ(k.restart_delay_s, 0.2);  // default
  const auto& st = (*s)[1];
  EXPECT_EQ(st.action, FaultAction::kStall);
  EXPECT_EQ(st.daemon, "tn-mapper");
  EXPECT_EQ(st.count, 1);
  EXPECT_DOUBLE_EQ(st.period_s, 2.0);  // default
  const auto& t = (*s)[2];
  EXPECT_EQ(t.action, FaultAction::kTerm);
  EXPECT_DOUBLE_EQ(t.t_s, 3.5);
  EXPECT_DOUBLE_EQ(t.restart_delay_s, 0.5);
  EXPECT_EQ(t.count, 2);
  EXPECT_EQ(tn::sitl::to_string(t.action), "term");
}

TEST(FaultSchedule, TheDriverCanOnlyBeStalled) {
  EXPECT_TRUE(parse_fault_schedule("stall:tn-driver@1").ok());
  const auto s = parse_fault_schedule("kill:tn-driver@1");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("only stall applies"), std::string::npos) << s.status().message();
}

struct BadCase {
  const char* text;
  const char* expect;  // a part of the message naming the field
};

TEST(FaultSchedule, BadInputNamesTheEntryAndField) {
  const BadCase cases[] = {
      {"kill:tn-foo@2", "--fault 'kill:tn-foo@2': DAEMON 'tn-foo' is not"},
      {"boom:tn-planner@2", "ACTION 'boom' is not kill, term or stall"},
      {"kill:tn-planner@abc", "T 'abc' is not a time"},
      {"kill:tn-planner@-1", "T '-1' is not a time"},
      {"kill:tn-planner@2+soon", "+D 'soon' is not a restart delay"},
      {"kill:tn-planner@2x1.5", "xN '1.5' is not a count"},
      {"kill:tn-planner@2x3/", "/P '' is not a period"},
      {"kill:tn-planner@2x0", "count N must be in [1, 1000]"},
      {"kill:tn-planner@2x1001", "count N must be in [1, 1000]"},
      {"kill:tn-planner@2+61", "restart delay D must be <= 60 s"},
      {"kill:tn-planner@2/1", "'/1' after T is not +D, xN or /P"},
      {"kill:tn-planner", "is not ACTION:DAEMON@T[+D][xN/P]"},
      {"kill:tn-planner@1,stall:tn-mapper", "--fault 'stall:tn-mapper' is not ACTION:DAEMON@T"},
      {"", "--fault is empty"},
  };
  for (const BadCase& c : cases) {
    const auto s = parse_fault_schedule(c.text);
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_EQ(s.status().code(), tn::ErrorCode::kInvalidArgument) << c.text;
    EXPECT_NE(s.status().message().find(c.expect), std::string::npos)
        << "'" << c.text << "' gave: " << s.status().message();
  }
}

TEST(FaultSchedule, TrailingCommaEndsTheList) {
  const auto s = parse_fault_schedule("stall:tn-mapper@4,");
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->size(), 1u);
}

}  // namespace
