#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::common {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ConfigSection, ReadsNestedValuesAndRanges) {
  const ConfigSection s = ConfigSection::FromString("a: {b: 2.5, c: [1, 2]}\nname: x\n", "t.yaml");
  const ConfigSection a = s.Section("a");
  EXPECT_DOUBLE_EQ(a.Number("b", Range::Positive(10)), 2.5);
  EXPECT_EQ(a.Numbers("c", 2, Range::Finite()), (std::vector<double>{1, 2}));
  EXPECT_EQ(s.String("name"), "x");
  EXPECT_NO_THROW(a.Finish());
  EXPECT_NO_THROW(s.Finish());
}

TEST(ConfigSection, ErrorsNameFileKeyValueAndRange) {
  const ConfigSection s =
      ConfigSection::FromString("m: -0.6\nn: .nan\nt: 1.5x\nlist: [1, 2, 3]\n", "robot.yaml");
  EXPECT_EQ(ErrorOf([&] { (void)s.Number("m", Range::Positive(100)); }),
            "robot.yaml: m = -0.6: out of range, allowed (0, 100]");
  EXPECT_EQ(ErrorOf([&] { (void)s.Number("n", Range::Positive(100)); }),
            "robot.yaml: n = .nan: must be finite, allowed range (0, 100]");
  EXPECT_EQ(ErrorOf([&] { (void)s.Number("t", Range::Positive(100)); }),
            "robot.yaml: t = 1.5x: must be a number");
  EXPECT_EQ(ErrorOf([&] { (void)s.Number("missing", Range::Positive(100)); }),
            "robot.yaml: missing: missing required key");
  EXPECT_EQ(ErrorOf([&] { (void)s.Numbers("list", 2, Range::Finite()); }),
            "robot.yaml: list = (a list of 3): must have 2 entries");
}

TEST(ConfigSection, UnknownKeyIsRejectedWithItsPath) {
  const ConfigSection s = ConfigSection::FromString("outer: {mass_kg: 1, mas_kg: 2}\n", "r.yaml");
  const ConfigSection o = s.Section("outer");
  (void)o.Number("mass_kg", Range::Positive(10));
  EXPECT_EQ(ErrorOf([&] { o.Finish(); }),
            "r.yaml: outer.mas_kg: unknown key (misspelled, or not used by this section)");
}

TEST(ConfigSection, FileErrors) {
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::LoadFile("/nonexistent/x.yaml"); }),
            "/nonexistent/x.yaml: cannot open the configuration file");
  EXPECT_NE(ErrorOf([] { (void)ConfigSection::FromString("a: [1, 2\n", "bad.yaml"); })
                .find("bad.yaml: YAML parse error"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::FromString("- 1\n- 2\n", "seq.yaml"); }),
            "seq.yaml: the text must be a YAML mapping of keys");
}

TEST(Range, Printing) {
  EXPECT_EQ(Range::Positive(5).ToString(), "(0, 5]");
  EXPECT_EQ(Range::Closed(-1, 2.5).ToString(), "[-1, 2.5]");
  EXPECT_FALSE(Range::Positive().Contains(0.0));
  EXPECT_FALSE(Range::Finite().Contains(std::nan("")));
}

}  // namespace
}  // namespace wheelleg::common
