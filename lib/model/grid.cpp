#include "model/grid.hpp"

namespace ffr::model {

double Region::base_gw() const {
  double s = ibr_capacity_gw;
  for (const auto& u : units) s += u.capacity_gw;
  return s;
}

double Region::inertia_h_s() const {
  double sh = 0.0;
  for (const auto& u : units) sh += u.capacity_gw * u.inertia_h_s;
  return sh / base_gw();
}

double Region::ibr_share() const { return ibr_capacity_gw / base_gw(); }

int Grid::region_index(const std::string& region_name) const {
  for (std::size_t i = 0; i < regions.size(); ++i) {
    if (regions[i].name == region_name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace ffr::model
