#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "wheel_leg_test_params.hpp"
#include "wheelleg/lqr/riccati.hpp"

namespace wheelleg {
namespace {

using testing::RunCli;

Eigen::MatrixXd FromJson(const nlohmann::json& j) {
  Eigen::MatrixXd m(j.size(), j[0].size());
  for (std::size_t r = 0; r < j.size(); ++r) {
    for (std::size_t c = 0; c < j[r].size(); ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = j[r][c];
  }
  return m;
}

TEST(CliLqr, CartPoleReproducesSeedSection13) {
  const auto r = RunCli("lqr --model cart-pole --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const double expected[4] = {-10.0000, -92.8749, -12.5438, -24.0854};  // seed 001 section 1.3
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(j["K"][0][i].get<double>(), expected[i], 0.5e-4);
  for (const char* key : {"A", "B", "K", "P", "eig"}) EXPECT_TRUE(j.contains(key)) << key;
}

TEST(CliLqr, DmBalanceMatchesIndependentLagrangianAtAnyLegLength) {
  for (double l0 : {0.065, 0.1, 0.14, 0.18}) {
    const auto r =
        RunCli("lqr --robot config/dm_balance.yaml --leg-length " + std::to_string(l0) + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    dynamics::WheelLegStateMatrix a;
    dynamics::WheelLegInputMatrix b;
    testing::LagrangianLinearization(testing::SeedGetKLengthPhysical(l0), &a, &b);
    const lqr::RiccatiResult ref = lqr::SolveCare(
        a, b, Eigen::Matrix<double, 6, 1>(1, 0.07, 10, 5, 300, 0.6).asDiagonal().toDenseMatrix(),
        Eigen::Vector2d(20, 1).asDiagonal().toDenseMatrix());
    ASSERT_TRUE(ref.ok());
    EXPECT_LE((FromJson(j["A"]) - a).norm(), 1e-9 * a.norm());
    EXPECT_LE((FromJson(j["B"]) - b).norm(), 1e-9 * b.norm());
    EXPECT_LE((FromJson(j["K"]) - ref.K).norm(), 1e-8 * ref.K.norm()) << "L0 = " << l0;
    EXPECT_EQ(j["eig"].size(), 6u);
  }
}

TEST(CliLqr, CustomWeightsAndDiscreteDesign) {
  const auto r = RunCli(
      "lqr --robot config/dm_balance.yaml --leg-length 0.14 --q 1,0.07,10,5,300,0.6 --r 20,1 --dt "
      "0.001 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["time"], "discrete");
  for (const auto& e : j["eig"]) EXPECT_LT(std::hypot(e[0].get<double>(), e[1].get<double>()), 1.0);
}

TEST(CliLqr, BadFlagsNameTheFlag) {
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"lqr --model cart-pole --bogus 1", "unknown flag --bogus"},
      {"lqr --model planet", "--model = 'planet': must be one of cart-pole|two-wheel"},
      {"lqr --robot config/dm_balance.yaml --leg-length 0.5",
       "--leg-length = 0.5: outside the robot's leg range [0.065, 0.18] m"},
      {"lqr --robot config/dm_balance.yaml --leg-length abc", "--leg-length = 'abc': not a number"},
      {"lqr --robot config/dm_balance.yaml --leg-length 0.1 --q 1,2,3",
       "--q = '1,2,3': expected 6 comma-separated numbers, got 3"},
      {"lqr --robot config/dm_balance.yaml --leg-length 0.1 --r 20,-1",
       "--r item 2 = -1: out of range"},
      {"lqr --robot config/dm_balance.yaml", "missing required flag --leg-length"},
      {"lqr --model cart-pole --robot config/dm_balance.yaml",
       "give exactly one of --model and --robot"},
      {"lqr --robot /nonexistent.yaml --leg-length 0.1",
       "/nonexistent.yaml: cannot open the configuration file"},
      {"frobnicate", "unknown subcommand 'frobnicate'"},
  };
  for (const auto& c : cases) {
    const auto r = RunCli(c.args);
    EXPECT_NE(r.exit_code, 0) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n got: " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
}

TEST(CliLqr, HelpListsFlags) {
  const auto r = RunCli("lqr --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--model", "--robot", "--leg-length", "--q", "--r", "--dt", "--json"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  }
}

TEST(CliGains, WritesJsonHeaderAndPlot) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("wheelleg_gains_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto r = RunCli("gains --robot config/rm_infantry.yaml --out " + (dir / "g.json").string() +
                        " --header " + (dir / "g.h").string() + " --plot " +
                        (dir / "g.png").string() + " --degree 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("max relative error"), std::string::npos);
  const auto j = nlohmann::json::parse(std::ifstream(dir / "g.json"));
  EXPECT_EQ(j["robot"], "rm_infantry");
  EXPECT_DOUBLE_EQ(j["leg_length_range_m"][0].get<double>(), 0.11);
  EXPECT_DOUBLE_EQ(j["leg_length_range_m"][1].get<double>(), 0.35);
  EXPECT_LT(j["max_relative_fit_error"].get<double>(), 0.05);
  std::ifstream h(dir / "g.h");
  const std::string header((std::istreambuf_iterator<char>(h)), {});
  EXPECT_NE(header.find("static const float wheelleg_gain_coeffs[2][6][4]"), std::string::npos);
  std::ifstream png(dir / "g.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  std::filesystem::remove_all(dir);
}

TEST(CliGains, BadFlags) {
  auto r = RunCli("gains --robot config/dm_balance.yaml --degree 9");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--degree = 9: out of range, allowed [1, 6]"), std::string::npos) << r.err;
  r = RunCli("gains --robot config/dm_balance.yaml --step 0.1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("fewer than the 4 a degree-3 fit needs"), std::string::npos) << r.err;
  r = RunCli("gains");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing required flag --robot"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace wheelleg
