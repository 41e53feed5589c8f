// Shape of the limbs (issue 12; bench shape and tests): per layer lumen area and height/width,
// smallest quad corner angle, inverted quads. Measurement only (never feeds the state).
#pragma once
#include <vector>

#include "sim/grid.hpp"
#include "sim/state.hpp"

namespace sim {

struct LayerShape {
  double area = 0;    // m^2: |vector area| of the layer's ring polygon
  double height = 0;  // m: z extent of the ring
  double width = 0;   // m: horizontal extent across the limb axis
};

// Layers of one limb in its original grid (rings of alive in-layer neighbours as built).
std::vector<LayerShape> layer_shapes(const State& s, const LimbLayout& lay);

struct QuadShape {
  double min_corner_deg = 180;  // smallest corner angle of an alive quad
  int inverted = 0;             // grid quads whose normal points into their layer's axis
  int quads = 0;
};
// Over the limbs' original grid quads (alive ones).
QuadShape quad_shape(const State& s, const std::vector<LimbLayout>& limbs);

}  // namespace sim
