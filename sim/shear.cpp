#include "sim/shear.hpp"

#include <algorithm>
#include <utility>
#include <vector>

namespace sim {

namespace {

bool usable(const Quad& q) { return q.alive() && !(q.flags & kQuadPartiallySplit); }

std::pair<uint32_t, uint32_t> key(uint32_t a, uint32_t b) { return {std::min(a, b), std::max(a, b)}; }

void add_link(State& s, uint32_t a, uint32_t b, double k, double c) {
  if (a == b) return;
  Link l;
  l.a = std::min(a, b);
  l.b = std::max(a, b);
  l.rest = norm(s.x[l.b] - s.x[l.a]);
  l.stiffness = k;
  l.damping = c;
  l.ring = 1;
  l.kind = LinkKind::Shear;
  s.links.push_back(l);
}

}  // namespace

size_t add_shear_links(State& s, uint32_t first_quad, uint32_t count, double stiffness, double damping) {
  const size_t before = s.links.size();
  for (uint32_t q = first_quad; q < first_quad + count && q < s.quads.size(); ++q) {
    if (!usable(s.quads[q])) continue;
    const auto& p = s.quads[q].p;
    add_link(s, p[0], p[2], stiffness, damping);
    add_link(s, p[1], p[3], stiffness, damping);
  }
  if (s.links.size() != before) s.topology_version += 1;
  return s.links.size() - before;
}

std::array<size_t, 2> sync_shear_links(State& s) {
  std::vector<std::pair<uint32_t, uint32_t>> want;
  for (const Quad& q : s.quads) {
    if (!usable(q)) continue;
    want.push_back(key(q.p[0], q.p[2]));
    want.push_back(key(q.p[1], q.p[3]));
  }
  std::sort(want.begin(), want.end());
  size_t died = 0;
  double ks = 0, cs = 0;
  std::vector<std::pair<uint32_t, uint32_t>> have;
  for (Link& l : s.links) {
    if (!l.alive || l.kind != LinkKind::Shear) continue;
    if (std::binary_search(want.begin(), want.end(), key(l.a, l.b))) {
      have.push_back(key(l.a, l.b));
      continue;
    }
    l.alive = false;
    ++died;
    ks += l.stiffness;
    cs += l.damping;
  }
  size_t added = 0;
  if (died > 0) {
    std::sort(have.begin(), have.end());
    const double k = ks / static_cast<double>(died), c = cs / static_cast<double>(died);
    for (const Quad& q : s.quads) {  // quad order: the seam quads come last
      if (!usable(q)) continue;
      for (auto [a, b] : {std::pair{q.p[0], q.p[2]}, std::pair{q.p[1], q.p[3]}}) {
        if (std::binary_search(have.begin(), have.end(), key(a, b))) continue;
        add_link(s, a, b, k, c);
        ++added;
      }
    }
    s.topology_version += 1;
  }
  return {died, added};
}

}  // namespace sim
