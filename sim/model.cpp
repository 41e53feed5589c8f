#include "sim/model.hpp"

#include <algorithm>

#include "sim/bending.hpp"
#include "sim/material.hpp"
#include "sim/skinning.hpp"

namespace sim {

std::shared_ptr<const Model> Model::compile(std::shared_ptr<const Scene> scene) {
  return std::shared_ptr<const Model>(new Model(std::move(scene)));
}

Model::Model(std::shared_ptr<const Scene> scene) : scene_(std::move(scene)) {
  const Scene& sc = *scene_;
  State& s = initial_;
  // The limbs' grids, with their wall material (links, shear links, masses) and hinges.
  std::vector<double> plate(sc.limbs.size(), 0), beta(sc.limbs.size(), 0);
  for (size_t l = 0; l < sc.limbs.size(); ++l) {
    limbs_.push_back(build_limb(sc.limbs[l], sc.local_meshes[l], static_cast<uint16_t>(l), s));
    plate[l] = apply_wall_material(sc.limbs[l], limbs_.back(), s);
    beta[l] = sc.limbs[l].wall.beta;
  }
  build_hinges(s, plate, beta);
  for (size_t l = 0; l < sc.limbs.size(); ++l) s.meshes.push_back(bind_mesh(sc.rest_meshes[l], s, limbs_[l]));
  init_tools(sc, s);
  s.warm_dv.assign(s.x.size(), Vec3{});
  s.warm_dv_prev.assign(s.x.size(), Vec3{});

  radius_.assign(s.x.size(), 0);
  particle_limb_.assign(s.x.size(), 0);
  for (size_t l = 0; l < limbs_.size(); ++l)
    for (uint32_t p = 0; p < limbs_[l].particle_count(); ++p) {
      radius_[limbs_[l].first_particle + p] = sc.limbs[l].particle_radius;
      particle_limb_[limbs_[l].first_particle + p] = static_cast<uint16_t>(l);
    }
  double m = 0, len = 0;
  for (size_t i = 0; i < s.x.size(); ++i)
    if (s.inv_mass[i] > 0) m += s.mass[i];
  for (const LimbLayout& lay : limbs_) len = std::max(len, lay.layer_spacing * (lay.layers - 1));
  energy_scale_ = m * norm(sc.gravity) * len;
}

}  // namespace sim
