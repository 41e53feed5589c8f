// The like-for-like peer of `staplesim bench peer`: Bullet's deformable world (implicit backward
// Euler, one Newton step, conjugate gradient) against staplesim's implicit Euler on the same hanging
// limb, timed interleaved at steady state. Only bench_peer.cpp uses it.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "sim/scene.hpp"

namespace bench {

// Runs the comparison for the 20 x 20 and 40 x 40 grids (quick: shorter settling and timing), appends
// a Markdown section body to `md` and the numbers to `j`. Returns false (and says why in `md`) when
// Bullet was not found at configure time.
bool deformable_peer(const sim::Scene& base, bool quick, std::string* md, nlohmann::json* j);

}  // namespace bench
