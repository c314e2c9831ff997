// The scripted operator source: timed commands, request edges delivered once, E-stop latched.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "alloc_counter.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/runtime/operator_command.hpp"

namespace wheelleg::runtime {
namespace {

OperatorCommand At(double t, double v, ModeRequest r = ModeRequest::kNone, bool estop = false) {
  OperatorCommand c;
  c.stamp_s = t;
  c.forward_speed_mps = v;
  c.request = r;
  c.estop = estop;
  c.deadman = true;
  return c;
}

TEST(ScriptedOperatorSource, DeliversCommandsWhenDueAndEdgesOnce) {
  ScriptedOperatorSource s({At(0.0, 0.0, ModeRequest::kStandUp), At(1.0, 0.5),
                            At(1.5, 0.7, ModeRequest::kBalance, true), At(1.6, 0.8)});
  OperatorCommand c;
  EXPECT_FALSE(s.Poll(-0.1, &c));
  EXPECT_TRUE(s.Poll(0.0, &c));
  EXPECT_EQ(c.request, ModeRequest::kStandUp);
  EXPECT_FALSE(s.Poll(0.5, &c));
  EXPECT_EQ(c.request, ModeRequest::kNone);  // delivered once
  EXPECT_DOUBLE_EQ(OperatorAge(c, 0.5), 0.5);
  EXPECT_TRUE(s.Poll(1.0, &c));
  EXPECT_DOUBLE_EQ(c.forward_speed_mps, 0.5);
  EXPECT_TRUE(s.Poll(2.0, &c));  // two entries at once: the newest values, the edge and E-stop
  EXPECT_DOUBLE_EQ(c.forward_speed_mps, 0.8);
  EXPECT_EQ(c.request, ModeRequest::kBalance);
  EXPECT_TRUE(c.estop);
  EXPECT_EQ(c.sequence, 3u);
  EXPECT_DOUBLE_EQ(OperatorAge(c, 2.0), 0.4);  // the script has ended: the command ages
}

TEST(ScriptedOperatorSource, OutOfOrderScriptIsAnError) {
  try {
    ScriptedOperatorSource s({At(1.0, 0), At(0.5, 0)});
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("operator script entry 1: stamp_s = 0.5"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ScriptedOperatorSource({At(std::numeric_limits<double>::quiet_NaN(), 0)}),
               common::ConfigError);
}

TEST(ScriptedOperatorSource, PollAllocatesNothing) {
  std::vector<OperatorCommand> script;
  for (int i = 0; i < 100; ++i) script.push_back(At(i * 1e-3, i));
  ScriptedOperatorSource s(std::move(script));
  OperatorCommand c;
  testing::AllocationScope scope;
  for (int i = 0; i < 200; ++i) (void)s.Poll(i * 1e-3, &c);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::runtime
