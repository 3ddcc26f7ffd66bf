#pragma once
/// @file primary_design.hpp
/// The per-region primary design of paper Sec. IV-A, eqs. (26)-(30):
/// minimise J(θ) over θ = (H_c, D_c, K̄_d, γ) within bounds, each region isolated, by
/// N seeded random starts (uniform in the bounds) of a local gradient solver (NLopt SLSQP or
/// Ipopt), keeping the best feasible end point. Optionally (beyond the paper) subject to the
/// isolated design-event nadir staying above the UFLS limit plus a margin.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/grid.hpp"
#include "primary/local_solver.hpp"
#include "primary/primary_cost.hpp"

namespace ffr::primary {

struct Bounds {
  std::array<double, 4> lower{0.0, 0.0, 0.0, 0.0};   ///< h_c, d_c, kbar_d, gamma
  std::array<double, 4> upper{2.5, 1.0, 30.0, 1.0};  ///< case sheet (paper Sec. VI)
};

/// The event of the nadir constraint: the cost's design step, or each region's own dimensioning
/// incident (model::Region::dimensioning_incident_pu, applied as ΔP = -incident).
enum class NadirEvent { kDesignStep, kDimensioningIncident };
/// Where the nadir constraint is evaluated: each region isolated (its own event), or the full
/// interconnected model with every region's primary control closed, for every region's event
/// applied alone (N events x N regions constraints, all regions' θ optimised jointly).
enum class NadirModel { kIsolated, kInterconnected };

struct DesignSettings {
  ConverterSettings converter;
  CostSettings cost;
  Bounds bounds;
  int starts = 20;
  std::uint64_t seed = 1;
  Backend backend = Backend::kNlopt;
  LocalOptions local;
  bool nadir_constraint = false;
  double nadir_margin_hz = 0.01;  ///< the isolated nadir must stay >= UFLS + margin
  NadirEvent nadir_event = NadirEvent::kDimensioningIncident;
  NadirModel nadir_model = NadirModel::kIsolated;
  int threads = 2;
  std::map<std::string, PrimaryParameters> reference;  ///< e.g. the paper's Table III
  std::string reference_source;
  std::string settings_file;

  /// Throws InputError naming the setting for bounds with min > max, negative ranges, etc.
  void Validate() const;
};

struct StartRecord {
  int index = 0;
  PrimaryParameters start, end;
  double cost = 0.0;
  double nadir_hz = 0.0;  ///< isolated nadir for the constraint's event (nadir_event_pu)
  int evaluations = 0;
  int iterations = 0;
  std::string status;
  bool converged = false;
  bool feasible = true;
  double time_s = 0.0;
};

struct RegionDesign {
  std::string name;
  PrimaryParameters theta;         ///< the reported optimum (the representative, see below)
  PrimaryParameters solver_point;  ///< the best start's end point as the solver left it
  double cost = 0.0;
  double k_eff = 0.0, m_eff = 0.0;  ///< (1-γ)K̄_d + γ D_c and 2 γ H_c
  bool identifiable = true;         ///< false when T_d = T_c: only (k_eff, m_eff) matter
  std::string representative_rule;
  double nadir_with_ibr_hz = 0.0, nadir_without_ibr_hz = 0.0;  ///< for the design step
  double nadir_event_pu = 0.0;  ///< ΔP of the constraint's event (the design step or -incident)
  double event_nadir_with_ibr_hz = 0.0, event_nadir_without_ibr_hz = 0.0;  ///< for that event
  std::vector<StartRecord> starts;
  int best_start = 0;
  int starts_at_best = 0;  ///< converged starts whose cost is within 1e-6 (relative) of the best
  std::optional<PrimaryParameters> reference;
  double reference_cost = 0.0, reference_nadir_hz = 0.0;
};

/// The interconnected constraint's outcome (NadirModel::kInterconnected).
struct InterconnectedOutcome {
  std::vector<double> event_pu;  ///< ΔP_k of event k (region k)
  Eigen::MatrixXd nadir_hz;      ///< (region j, event k) at the design, full model
  Eigen::MatrixXd start_nadir_hz;  ///< the same at the per-region multistart's optimum
  double floor_hz = 0.0;         ///< UFLS + margin
  int evaluations = 0;
  std::string status;
  bool converged = false;
  /// margin (j, k) = nadir - floor; binding: margin <= this (Hz)
  static constexpr double kBindingTolerance = 1e-6;
};

struct PrimaryDesign {
  std::string grid_name, grid_file, grid_hash;
  double f0_hz = 60.0, ufls_deviation_hz = -0.15;
  DesignSettings settings;
  std::vector<RegionDesign> regions;
  std::optional<InterconnectedOutcome> interconnected;
};

/// Called after every finished start: (region name, start index, number of starts, record).
using StartProgress = std::function<void(const std::string&, int, int, const StartRecord&)>;

/// The multistart design of every region. Results do not depend on the number of threads: each
/// start's point is drawn from its own generator, seeded by (seed, region index, start index).
/// Throws InputError if no start of a region is feasible, or if the interconnected constraint
/// cannot be met (naming the region and the event, and the best nadir reached).
PrimaryDesign design_primary(const model::Grid& grid, const DesignSettings& settings,
                             const StartProgress& progress = {});

/// ΔP (pu) of the nadir constraint's event in region `region`: the design step, or
/// -dimensioning_incident_pu of the region.
double nadir_event_pu(const model::Grid& grid, const DesignSettings& settings, int region);

/// The random start `index` of region `region_index` (uniform in the bounds).
std::array<double, 4> random_start(std::uint64_t seed, int region_index, int index,
                                   const Bounds& bounds);

/// With T_d = T_c, the representative of the optimal set {θ in bounds : k_eff(θ) = k,
/// m_eff(θ) = m}: its point nearest to the centre of the bounds, distance measured in
/// bound-normalised coordinates (each parameter divided by its range). A neutral, deterministic
/// choice that keeps every parameter as far from its limits as the set allows. nullopt if the
/// set has no point in the bounds.
std::optional<PrimaryParameters> representative(double k_eff, double m_eff, const Bounds& bounds);

}  // namespace ffr::primary
