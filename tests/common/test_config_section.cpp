#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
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
  EXPECT_NE(ErrorOf([] {
              (void)ConfigSection::FromString("a: [1, 2\n", "bad.yaml");
            }).find("bad.yaml: YAML parse error"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::FromString("- 1\n- 2\n", "seq.yaml"); }),
            "seq.yaml: the text must be a YAML mapping of keys");
}

TEST(ConfigSection, DuplicateKeysAreRejectedAtEveryLevel) {
  // yaml-cpp keeps both entries and operator[] returns the first: without the check the second
  // value would be silently ignored.
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::FromString("a: 1\nb: 2\na: 3\n", "d.yaml"); }),
            "d.yaml: a: duplicate key (lines 1 and 3): each key may appear once");
  EXPECT_EQ(ErrorOf([] {
              (void)ConfigSection::FromString("outer:\n  x: 1\n  y: 2\n  x: 1\n", "d.yaml");
            }),
            "d.yaml: outer.x: duplicate key (lines 2 and 4): each key may appear once");
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::FromString("l: [{p: 1, p: 2}]\n", "d.yaml"); }),
            "d.yaml: l[0].p: duplicate key (lines 1 and 1): each key may appear once");
  // Every duplicate is named, one line each.
  EXPECT_EQ(
      ErrorOf([] { (void)ConfigSection::FromString("a: 1\na: 2\nb: {c: 1, c: 2}\n", "d.yaml"); }),
      "d.yaml: a: duplicate key (lines 1 and 2): each key may appear once\n"
      "d.yaml: b.c: duplicate key (lines 3 and 3): each key may appear once");
}

TEST(ConfigSection, StructureProblemsCanBeCollectedInsteadOfThrown) {
  std::vector<std::string> problems;
  const ConfigSection s = ConfigSection::FromString("a: 1\na: 2\n", "d.yaml", &problems);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0], "d.yaml: a: duplicate key (lines 1 and 2): each key may appear once");
  EXPECT_DOUBLE_EQ(s.Number("a", Range::Finite()), 1.0);  // the first one, as yaml-cpp
}

TEST(ConfigSection, NonScalarKeysAreAConfigErrorNotAYamlException) {
  EXPECT_EQ(ErrorOf([] { (void)ConfigSection::FromString("? [a, b]\n: 1\n", "k.yaml"); }),
            "k.yaml: (a list) (line 1): a key must be a plain non-empty name, not (a list)");
  // Collected, the section stays usable: Keys() and Finish() do not throw yaml-cpp exceptions.
  std::vector<std::string> problems;
  const ConfigSection s = ConfigSection::FromString("? {x: 1}\n: 1\nb: 2\n", "k.yaml", &problems);
  EXPECT_EQ(problems.size(), 1u);
  EXPECT_EQ(s.Keys().size(), 2u);
  EXPECT_NE(ErrorOf([&] { s.Finish(); }).find("unknown key"), std::string::npos);
}

TEST(ConfigSection, MalformedYamlOfAnyKindIsAConfigError) {
  // Hand-picked malformed documents (each a different yaml-cpp failure path) plus a
  // deterministic pseudo-random byte fuzz: nothing may crash or escape as another exception.
  std::vector<std::string> docs = {"a: [1, 2\n",
                                   "a: {b: 1\n",
                                   "a: \"unterminated\n",
                                   "\t- x\n",
                                   "a: *undefined\n",
                                   "a: &x 1\nb: &x 2\nc: *x\n",
                                   "%YAML 9.9\n---\na: 1\n",
                                   "--- !<!> x\n",
                                   ":\n",
                                   std::string(3000, '['),
                                   std::string(3000, '{'),
                                   "a:\n" + std::string(200, ' ') + "- 1\n",
                                   std::string("a: 1\0b: 2\n", 10),     // embedded NUL
                                   std::string("\xff\xfe\x00\x00", 4),  // UTF-32LE BOM
                                   "? ? ? ?\n",
                                   "a: !!binary ~~~\n",
                                   "[a]: 1\n",
                                   "a: b: c\n",
                                   "- a\nb: 1\n",
                                   "a: |\n x\n y\n z\n"};
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  const std::string alphabet = "ab:{}[],-?&*!|>'\"#%@ \n\t0.e";
  for (int n = 0; n < 3000; ++n) {
    std::string doc;
    const int length = 1 + static_cast<int>(state % 40);
    for (int i = 0; i < length; ++i) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      doc += alphabet[(state >> 33) % alphabet.size()];
    }
    docs.push_back(doc);
  }
  int parsed = 0, rejected = 0;
  for (const auto& doc : docs) {
    try {
      const ConfigSection s = ConfigSection::FromString(doc, "fuzz.yaml");
      for (const auto& k : s.Keys()) {
        if (s.Has(k)) (void)ErrorOf([&] { (void)s.Number(k, Range::Finite()); });
      }
      ++parsed;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.yaml: ", 0), 0u) << e.what();
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 20);  // the corpus does exercise the error paths
  EXPECT_GT(parsed, 0);
}

TEST(ConfigSection, AliasBombIsRejected) {
  // 9 levels of 10 aliases each: 10^9 nodes if expanded.
  std::string doc = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    std::string p = "*a";  // appended piecewise (GCC 12 -Wrestrict false positive)
    p += std::to_string(i - 1);
    doc += "a";
    doc += std::to_string(i);
    doc += ": &a";
    doc += std::to_string(i);
    doc += " [";
    doc += p;
    for (int k = 1; k < 10; ++k) doc += ", " + p;
    doc += "]\n";
  }
  EXPECT_NE(ErrorOf([&] {
              (void)ConfigSection::FromString(doc, "bomb.yaml");
            }).find("bomb.yaml: the document has more than 200000 nodes"),
            std::string::npos);
}

// Collecting mode (`wheelleg check`): each bad value is recorded with the message the normal
// mode throws, a placeholder inside the allowed range is returned, and reading goes on.
TEST(ConfigSection, CollectingModeRecordsEveryProblemWithTheMessageNormalModeThrows) {
  const std::string text =
      "m: -0.6\nn: .nan\nt: 1.5x\ni: 2.5\nlist: [1, -2, 3, -4]\ns: maybe\nb: yes\n"
      "sub: {x: 0, typo_a: 1, typo_b: 2}\nnot_map: 3\n";
  const ConfigSection strict = ConfigSection::FromString(text, "c.yaml");
  std::vector<std::string> problems;
  ConfigSection s = ConfigSection::FromString(text, "c.yaml");
  EXPECT_FALSE(s.collecting());
  s.CollectProblems(&problems);
  EXPECT_TRUE(s.collecting());
  EXPECT_TRUE(s.Clean());

  // Each getter: the problem is the one the strict section throws; the value is in range.
  const double m = s.Number("m", Range::Positive(100));
  EXPECT_TRUE(Range::Positive(100).Contains(m)) << m;
  const double n = s.Number("n", Range::Closed(-1, 1));
  EXPECT_TRUE(Range::Closed(-1, 1).Contains(n)) << n;
  (void)s.Number("t", Range::Finite());
  const long i = s.Integer("i", 3, 9);
  EXPECT_GE(i, 3);
  EXPECT_LE(i, 9);
  const std::vector<double> list = s.Numbers("list", 4, Range::Positive(10));
  ASSERT_EQ(list.size(), 4u);
  EXPECT_EQ(list[0], 1.0);
  EXPECT_EQ(list[2], 3.0);
  for (double v : list) EXPECT_TRUE(Range::Positive(10).Contains(v)) << v;
  EXPECT_EQ(s.String("s", {"yes_really", "no"}), "yes_really");
  EXPECT_FALSE(s.Bool("b"));
  (void)s.Number("missing", Range::Finite());
  EXPECT_EQ(problems, (std::vector<std::string>{
                          ErrorOf([&] { (void)strict.Number("m", Range::Positive(100)); }),
                          ErrorOf([&] { (void)strict.Number("n", Range::Closed(-1, 1)); }),
                          ErrorOf([&] { (void)strict.Number("t", Range::Finite()); }),
                          ErrorOf([&] { (void)strict.Integer("i", 3, 9); }),
                          "c.yaml: list[1] = -2: out of range, allowed (0, 10]",  // every bad entry
                          "c.yaml: list[3] = -4: out of range, allowed (0, 10]",
                          ErrorOf([&] {
                            (void)strict.String("s", {"yes_really", "no"});
                          }),
                          ErrorOf([&] { (void)strict.Bool("b"); }),
                          ErrorOf([&] { (void)strict.Number("missing", Range::Finite()); }),
                      }));
  EXPECT_EQ(problems[0], "c.yaml: m = -0.6: out of range, allowed (0, 100]");
  EXPECT_EQ(problems[8], "c.yaml: missing: missing required key");
  EXPECT_TRUE(s.Bad("m"));
  EXPECT_TRUE(s.Bad("list"));
  EXPECT_FALSE(s.Bad("sub"));
  EXPECT_FALSE(s.Clean());

  // Every unknown key of a section, not only the first; a clean sub-section stays clean.
  problems.clear();
  const ConfigSection sub = s.Section("sub");
  EXPECT_EQ(sub.Number("x", Range::Finite()), 0.0);
  EXPECT_TRUE(sub.Clean());
  sub.Finish();
  EXPECT_EQ(problems,
            (std::vector<std::string>{
                "c.yaml: sub.typo_a: unknown key (misspelled, or not used by this section)",
                "c.yaml: sub.typo_b: unknown key (misspelled, or not used by this section)"}));
  EXPECT_FALSE(sub.Clean());
  EXPECT_TRUE(s.Bad("sub.typo_a"));

  // A missing or non-mapping sub-section is one problem; reading it gives placeholders silently.
  problems.clear();
  const ConfigSection gone = s.Section("absent");
  EXPECT_TRUE(Range::Positive(5).Contains(gone.Number("y", Range::Positive(5))));
  EXPECT_EQ(gone.Section("deeper").Integer("z", 1, 1), 1);
  EXPECT_TRUE(gone.Keys().empty());
  gone.Finish();
  const ConfigSection not_map = s.Section("not_map");
  (void)not_map.String("w");
  EXPECT_EQ(problems, (std::vector<std::string>{"c.yaml: absent: missing required key",
                                                "c.yaml: not_map = 3: must be a mapping of keys"}));
  EXPECT_TRUE(gone.Bad("y"));
  EXPECT_FALSE(gone.Clean());
}

TEST(ConfigSection, RejectThrowsInNormalModeAndRecordsOncePerKeyWhenCollecting) {
  const ConfigSection strict = ConfigSection::FromString("a: 1\nb: 2\n", "r.yaml");
  EXPECT_EQ(ErrorOf([&] { strict.Reject("a", "1", "must be odd and even"); }),
            "r.yaml: a = 1: must be odd and even");
  EXPECT_TRUE(strict.Clean());  // normal mode never records
  EXPECT_FALSE(strict.Bad("a"));

  std::vector<std::string> problems;
  ConfigSection s = ConfigSection::FromString("a: 1\nb: 2\nc: -1\n", "r.yaml");
  s.CollectProblems(&problems);
  s.Reject("a", "1", "first problem");
  s.Reject("a", "1", "second problem of the same key: a consequence of the first");
  s.Reject("b", "2", "another key");
  (void)s.Number("c", Range::Positive());
  s.Reject("c", "-1", "a check on a placeholder value");  // c already has its problem
  EXPECT_EQ(problems,
            (std::vector<std::string>{"r.yaml: a = 1: first problem", "r.yaml: b = 2: another key",
                                      "r.yaml: c = -1: out of range, allowed (0, inf]"}));
  // Sections share the bookkeeping: a sub-section's problem makes its parents unclean.
  std::vector<std::string> more;
  ConfigSection root = ConfigSection::FromString("x: {y: {z: 1}}\nw: 2\n", "n.yaml");
  root.CollectProblems(&more);
  const ConfigSection y = root.Section("x").Section("y");
  y.Reject("z", "1", "bad");
  EXPECT_FALSE(root.Clean());
  EXPECT_FALSE(root.Section("x").Clean());
  EXPECT_TRUE(root.Bad("x.y.z"));
  EXPECT_TRUE(root.Section("x").Bad("y"));  // a problem inside y
  EXPECT_FALSE(root.Bad("w"));
  EXPECT_EQ(more, (std::vector<std::string>{"n.yaml: x.y.z = 1: bad"}));
}

TEST(Range, Printing) {
  EXPECT_EQ(Range::Positive(5).ToString(), "(0, 5]");
  EXPECT_EQ(Range::Closed(-1, 2.5).ToString(), "[-1, 2.5]");
  EXPECT_FALSE(Range::Positive().Contains(0.0));
  EXPECT_FALSE(Range::Finite().Contains(std::nan("")));
}

}  // namespace
}  // namespace wheelleg::common
