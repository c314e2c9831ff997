#pragma once
/// @file robot_check.hpp
/// `wheelleg check`: everything the loader checks (robot_config.hpp), collected instead of
/// stopping at the first problem, plus the analyses that are too slow for every load:
///   - bus load per bus at the loop rate (drivers::ComputeBusLoad, reported for every bus);
///   - the exported LQR gain schedule, designed as `wheelleg gains` designs it by default
///     (discrete-time DARE at the loop period 1 / can.loop_rate_hz, ZOH, fitted by the file's
///     lqr.fit_degree), evaluated AS FITTED on a 1 mm grid of the leg-length range and on every
///     sample: the spectral radius of the sampled loop Ad - Bd K(L0) must be below 1 at every
///     leg length, and its delay margin (lqr/sampled_loop.hpp) is reported per leg length.
///   - warning: the operating region (leg-length range x hip angle within +-theta_max_rad) inside
///     the five-bar workspace within the joint limits.
/// Every problem of every section is reported, several within one section too: the sections
/// are parsed in collecting mode (common/config_section.hpp), where a bad value is recorded with
/// the message the loader would throw and a placeholder stands in for it so parsing goes on.
/// A key reports only its first problem, and checks against a bad value are skipped. The
/// placeholders never leave the checker: `config` (and the analyses below) only when no section
/// has a problem. The first problem listed is the loader's error on the same file.

#include <optional>
#include <string>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::robot {

/// How the checked gain schedule is designed.
enum class GainDesign {
  kLoopRate,    ///< DARE at the loop period (what `wheelleg gains` exports by default)
  kContinuous,  ///< CARE, as the seed (`wheelleg gains --continuous`), run at the loop period
};

struct GainMarginSample {
  double leg_length_m = 0.0;
  double spectral_radius = 0.0;  ///< of the sampled loop with the fitted K(L0), no delay
  double delay_margin_s = 0.0;   ///< extra transport delay it tolerates (lqr/sampled_loop.hpp)
  bool delay_margin_capped = false;
};

struct RobotCheckReport {
  std::string source;
  std::vector<std::string> problems;  ///< every problem found, one complete message each
  /// Findings that do not make the file wrong (exit code unchanged): poses of the operating
  /// region (leg range x hip angle within +-limits.theta_max_rad) the five-bar cannot take.
  std::vector<std::string> warnings;
  std::optional<RobotConfig> config;  ///< when every section parsed
  std::vector<drivers::BusLoad> bus_loads;
  double max_bus_load = 0.0;
  GainDesign design = GainDesign::kLoopRate;
  double loop_period_s = 0.0;
  std::vector<GainMarginSample> gain_margins;  ///< at each schedule sample (the 1 mm grid is
                                               ///< checked, its worst point is added if new)
  [[nodiscard]] bool ok() const { return problems.empty(); }
};

/// Checks a robot file; never throws for a bad file (a missing file is one problem).
RobotCheckReport CheckRobotFile(const std::string& path, GainDesign design = GainDesign::kLoopRate);
/// The same for YAML text.
RobotCheckReport CheckRobotText(const std::string& yaml_text, const std::string& source_name,
                                GainDesign design = GainDesign::kLoopRate);

}  // namespace wheelleg::robot
