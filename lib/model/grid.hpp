#pragma once
/// @file grid.hpp
/// The grid description `ffr.grid/1` once loaded and validated (docs/grid.md documents every
/// field). All quantities keep the units of their JSON keys; derived per-region quantities
/// follow the paper's CoI formulas (eqs. (5), (13), (22)).
#include <optional>
#include <string>
#include <vector>

#include "model/turbine_model.hpp"

namespace ffr::model {

struct Unit {
  std::string name;            ///< optional label; "" if none
  std::string type;            ///< a unit type of unit_types()
  std::string model;           ///< the turbine model that type uses
  double capacity_gw = 0.0;    ///< rated capacity (proxy for apparent power, paper Sec. III-D)
  double inertia_h_s = 0.0;    ///< H on the unit's own rating
  bool governor = true;        ///< false: inertia only (governor blocked or unit at its limit)
  std::string parameter_set;   ///< name of the set used ("" = the model's defaults)
  ParameterValues parameters;  ///< complete, after the unit's overrides
};

struct Region {
  std::string name;
  double damping_pu = 1.0;  ///< D_i on the region base
  double ibr_capacity_gw = 0.0;
  /// The largest credible loss of infeed in this region (its dimensioning incident), pu of its
  /// S_T, a positive magnitude (applied as ΔP = −incident: generation minus load). Given in the
  /// grid file, or the largest single unit's capacity / S_T (the N-1 loss of the largest infeed).
  double dimensioning_incident_pu = 0.0;
  bool dimensioning_incident_given = false;
  std::vector<Unit> units;
  std::optional<double> reference_inertia_h_s;  ///< a published H_i to compare with, if any
  std::string reference_source;

  /// S_T(i) = Σ unit capacities + IBR capacity, GW.
  double base_gw() const;
  /// H_i = Σ S_m H_m / S_T (paper eq. (5)), s.
  double inertia_h_s() const;
  /// λ_i = S_IBR / S_T (paper eq. (22)).
  double ibr_share() const;
};

struct TieLine {
  std::string name;
  std::string from, to;
  std::size_t from_index = 0, to_index = 0;
  double capacity_gw = 0.0;
  double synchronizing_gw = 0.0;  ///< T_l, GW per rad (explicit or derived by the rule)
  bool synchronizing_derived = true;
  double limit_pu = 0.2;  ///< |ΔP_l| limit, pu of the system base
};

/// The frequency limits a design is judged against (docs/grid.md, "Grid code"). Thresholds are
/// absolute frequencies; the deviations from f0 follow from Grid::ufls_deviation_hz() and
/// Grid::over_frequency_deviation_hz().
struct GridCode {
  double ufls_threshold_hz = 0.0;           ///< first under-frequency load-shedding stage, < f0
  double over_frequency_threshold_hz = 0.0;  ///< over-frequency protection, > f0
  double rocof_limit_hz_per_s = 1.0;         ///< |RoCoF| limit over the window below
  double rocof_window_s = 0.5;               ///< the RoCoF measurement window
  double recovery_band_hz = 0.05;            ///< half-width of the band around f0 to return to
  double recovery_time_s = 900.0;            ///< time after the incident to be back in the band
  std::string source;                        ///< where the values come from ("" = not stated)
  std::vector<std::string> defaulted;        ///< the keys that took their documented default
};

struct Grid {
  std::string name;
  std::string description;
  std::string source_file;
  std::string source_hash;  ///< io::sha256_hex of the file's bytes
  double f0_hz = 60.0;
  double system_base_gw = 0.0;
  double ufls_threshold_hz = 0.0;  ///< the same as grid_code.ufls_threshold_hz
  GridCode grid_code;
  double synchronizing_angle_deg = 30.0;
  std::string tie_frequency_unit = "pu";  ///< "pu" (paper, literal) or "hz" (factor f0)
  std::vector<Region> regions;
  std::vector<TieLine> tie_lines;

  /// UFLS threshold as a deviation from f0, Hz (negative).
  double ufls_deviation_hz() const { return ufls_threshold_hz - f0_hz; }
  /// Over-frequency threshold as a deviation from f0, Hz (positive).
  double over_frequency_deviation_hz() const {
    return grid_code.over_frequency_threshold_hz - f0_hz;
  }
  /// Index of the region called `name`, or -1.
  int region_index(const std::string& name) const;
};

/// Loads and validates a grid file. Throws InputError with file, JSON pointer, value and the
/// expectation for every violation (see docs/grid.md).
Grid load_grid(const std::string& path);
/// Same, from a parsed document; `origin` names it in messages. `origins` (may be null) names
/// where values put into the document came from (a scenario's grid_set, a study's axes): a
/// complaint about one of them names its source too.
Grid parse_grid(const io::Json& document, const std::string& origin,
                const io::Origins* origins = nullptr);

}  // namespace ffr::model
