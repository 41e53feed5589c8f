#include "sim/tissue_contact.hpp"

#include "sim/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sim {

double closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, double w[3]) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  auto set = [&](double u, double v, double x) { w[0] = u; w[1] = v; w[2] = x; };
  if (d1 <= 0 && d2 <= 0) { set(1, 0, 0); return norm2(p - a); }
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) { set(0, 1, 0); return norm2(p - b); }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    set(1 - v, v, 0);
    return norm2(p - (a + ab * v));
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) { set(0, 0, 1); return norm2(p - c); }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double v = d2 / (d2 - d6);
    set(1 - v, 0, v);
    return norm2(p - (a + ac * v));
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double v = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    set(0, 1 - v, v);
    return norm2(p - (b + (c - b) * v));
  }
  const double den = 1.0 / (va + vb + vc);
  const double v = vb * den, x = vc * den;
  set(1 - v - x, v, x);
  return norm2(p - (a + ab * v + ac * x));
}

void TissueContact::neighbours(const State& s) {
  if (nb_version_ == s.topology_version && nb_links_ == s.links.size() && nb_n_ == s.x.size()) return;
  nb_version_ = s.topology_version;
  nb_links_ = s.links.size();
  nb_n_ = s.x.size();
  const size_t n = s.x.size();
  nb_start_.assign(n + 1, 0);
  rest_max_ = 0;
  for (const Link& l : s.links) {
    if (!l.alive || l.ring != 1 || l.a == l.b) continue;
    ++nb_start_[l.a + 1];
    ++nb_start_[l.b + 1];
    if (l.kind != LinkKind::Shear) rest_max_ = std::max(rest_max_, l.rest);
  }
  for (size_t i = 0; i < n; ++i) nb_start_[i + 1] += nb_start_[i];
  nb_.assign(nb_start_[n], 0);
  std::vector<uint32_t> fill(nb_start_.begin(), nb_start_.end() - 1);
  for (const Link& l : s.links) {
    if (!l.alive || l.ring != 1 || l.a == l.b) continue;
    nb_[fill[l.a]++] = l.b;
    nb_[fill[l.b]++] = l.a;
  }
  for (size_t i = 0; i < n; ++i) std::sort(nb_.begin() + nb_start_[i], nb_.begin() + nb_start_[i + 1]);
}

void TissueContact::build_pairs(const State& s, const std::vector<uint16_t>& limb, double infl, bool self,
                                const std::vector<Vec3>* rest, const std::vector<double>& rc) {
  const size_t n = s.x.size();
  pairs_.clear();
  // Grid over the particles' bounding box; the quads, inflated by r_c, are binned into the cells
  // their bounding box overlaps (counting sort in quad order, so each cell lists its quads in
  // index order); each particle then tests the quads of its own cell only (one cell per particle:
  // every pair once).
  Vec3 lo = s.x[0], hi = s.x[0];
  for (const Vec3& p : s.x)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  double h = 0.5 * rest_max_ + 2 * infl;
  auto dims = [&](double cell, long long d[3]) {
    for (int k = 0; k < 3; ++k) d[k] = static_cast<long long>((hi[k] - lo[k]) / cell) + 1;
  };
  long long d[3];
  dims(h, d);
  const long long cap = 8 * static_cast<long long>(n) + 4096;
  while (d[0] * d[1] * d[2] > cap) {
    h *= 2;
    dims(h, d);
  }
  const double inv_h = 1.0 / h;
  const size_t cells = static_cast<size_t>(d[0] * d[1] * d[2]);
  auto cell_coord = [&](double v, int k) {
    long long c = static_cast<long long>((v - lo[k]) * inv_h);
    return std::clamp<long long>(c, 0, d[k] - 1);
  };

  // Alive quads: inflated bounding box, bounding sphere (centre: corner average, radius + r_c),
  // and their cell ranges.
  qbox_.clear();
  for (uint32_t qi = 0; qi < s.quads.size(); ++qi) {
    const Quad& q = s.quads[qi];
    if (!q.alive()) continue;
    const Vec3 &c0 = s.x[q.p[0]], &c1 = s.x[q.p[1]], &c2 = s.x[q.p[2]], &c3 = s.x[q.p[3]];
    QuadBox b;
    b.quad = qi;
    b.lo = c0;
    b.hi = c0;
    for (const Vec3* c : {&c1, &c2, &c3})
      for (int k = 0; k < 3; ++k) {
        b.lo[k] = std::min(b.lo[k], (*c)[k]);
        b.hi[k] = std::max(b.hi[k], (*c)[k]);
      }
    for (int k = 0; k < 3; ++k) {
      b.lo[k] -= infl;
      b.hi[k] += infl;
    }
    b.c = ((c0 + c1) + (c2 + c3)) * 0.25;
    const double qr = std::sqrt(std::max(std::max(norm2(c0 - b.c), norm2(c1 - b.c)), std::max(norm2(c2 - b.c), norm2(c3 - b.c)))) + infl;
    b.r2 = qr * qr;
    for (int k = 0; k < 3; ++k) {
      b.c0[k] = static_cast<int32_t>(cell_coord(b.lo[k], k));
      b.c1[k] = static_cast<int32_t>(cell_coord(b.hi[k], k));
    }
    qbox_.push_back(b);
  }
  cell_start_.assign(cells + 1, 0);
  auto each_cell = [&](const QuadBox& b, auto&& fn) {
    for (long long cz = b.c0[2]; cz <= b.c1[2]; ++cz)
      for (long long cy = b.c0[1]; cy <= b.c1[1]; ++cy)
        for (long long cx = b.c0[0]; cx <= b.c1[0]; ++cx) fn(static_cast<size_t>(cx + d[0] * (cy + d[1] * cz)));
  };
  for (const QuadBox& b : qbox_) each_cell(b, [&](size_t c) { ++cell_start_[c + 1]; });
  for (size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(cell_start_[cells]);
  cell_of_.assign(cell_start_.begin(), cell_start_.end() - 1);  // next free slot per cell
  for (uint32_t k = 0; k < qbox_.size(); ++k) each_cell(qbox_[k], [&](size_t c) { cell_items_[cell_of_[c]++] = k; });

  auto excluded = [&](uint32_t p, const Quad& q) {
    const uint32_t* b = nb_.data() + nb_start_[p];
    const uint32_t* e = nb_.data() + nb_start_[p + 1];
    for (uint32_t c : q.p)
      if (c == p || std::binary_search(b, e, c)) return true;
    if (rest && limb[p] == q.limb) {
      const std::vector<Vec3>& r = *rest;
      double w[3];
      const double d2 = std::min(closest_on_triangle(r[p], r[q.p[0]], r[q.p[1]], r[q.p[2]], w),
                                 closest_on_triangle(r[p], r[q.p[0]], r[q.p[2]], r[q.p[3]], w));
      if (d2 < rc[p] * rc[p]) return true;
    }
    return false;
  };

  for (uint32_t p = 0; p < n; ++p) {
    const Vec3& xp = s.x[p];
    const size_t c = static_cast<size_t>(cell_coord(xp.x, 0) + d[0] * (cell_coord(xp.y, 1) + d[1] * cell_coord(xp.z, 2)));
    for (uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const QuadBox& b = qbox_[cell_items_[k]];
      if (xp.x < b.lo.x || xp.x > b.hi.x || xp.y < b.lo.y || xp.y > b.hi.y || xp.z < b.lo.z || xp.z > b.hi.z) continue;
      if (norm2(xp - b.c) > b.r2) continue;
      const Quad& q = s.quads[b.quad];
      if (!self && limb[p] == q.limb) continue;
      if (excluded(p, q)) continue;
      pairs_.push_back({p, b.quad});
    }
  }
}

void TissueContact::terms(const Scene& sc, const State& s, const std::vector<double>& radius,
                          const std::vector<uint16_t>& limb, ForceTerms& out, ContactStats* stats,
                          const std::vector<Vec3>* rest, Parallel* par) {
  ContactStats st;
  const ContactSpec& cs = sc.contact;
  const size_t n = s.x.size();
  const double* im = s.inv_mass.data();
  // Table.
  if (sc.table.present) {
    out.table_z.resize(n);
    for (uint32_t i = 0; i < n; ++i) out.table_z[i] = sc.table.height + radius[i] + cs.margin;
    for (uint32_t i = 0; i < n; ++i) {
      if (!(im[i] > 0)) continue;
      const double depth = out.table_z[i] - s.x[i].z;
      if (!(depth > 0)) continue;
      TableTerm t;
      t.p = i;
      t.depth = depth;
      t.k = cs.table_stiffness;
      t.c = cs.table_damping;
      t.ct = sc.table.friction * (cs.table_stiffness * depth) / cs.slip_speed;
      out.table.push_back(t);
    }
    st.table = static_cast<int>(out.table.size());
  }
  if (n == 0 || !(cs.stiffness > 0 || cs.damping > 0)) {
    if (stats) *stats = st;
    return;
  }
  neighbours(s);
  if (rest && rest->size() != n) rest = nullptr;
  rc_.resize(n);
  double rc_max = 0;
  for (uint32_t i = 0; i < n; ++i) {
    rc_[i] = (cs.thickness >= 0 ? cs.thickness : radius[i]) + cs.margin;
    rc_max = std::max(rc_max, rc_[i]);
  }
  if (!(rc_max > 0)) {
    if (stats) *stats = st;
    return;
  }

  // Candidate pairs (Verlet list): every (particle, quad) pair that passes the broadphase inflated
  // by r_c + skin, rebuilt when the topology changed or any particle moved more than 0.4 skin since
  // the last build. A pair within r_c now was within r_c + 2 (0.4 skin) < r_c + skin of the quad at
  // the build (the quad's points move no more than its corners), so the list holds every pair the
  // narrow phase can accept, in (particle, quad) order: the contacts do not depend on when the list
  // was built (a fresh TissueContact, e.g. after a checkpoint restore, gives the same bits).
  const double skin = rc_max;
  bool rebuild = !(list_n_ == n && list_version_ == s.topology_version && list_quads_ == s.quads.size() &&
                   list_rc_ == rc_max && list_self_ == cs.self && list_rest_ == (rest != nullptr));
  if (!rebuild) {
    const double lim = (0.4 * skin) * (0.4 * skin);
    for (uint32_t i = 0; i < n && !rebuild; ++i) rebuild = !(norm2(s.x[i] - x_ref_[i]) <= lim);
  }
  if (rebuild) {
    build_pairs(s, limb, rc_max + skin, cs.self, rest, rc_);
    list_rest_ = rest != nullptr;
    x_ref_ = s.x;
    list_n_ = n;
    list_version_ = s.topology_version;
    list_quads_ = s.quads.size();
    list_rc_ = rc_max;
    list_self_ = cs.self;
  }

  // Narrow phase over the list. Each pair's stencil depends on that pair alone, so with two threads
  // (the implicit integrator's worker, sim/parallel.hpp) the first half of the list is appended on
  // the caller and the second into tail_, appended after it: the same stencils in the same order.
  struct Half {
    int candidates = 0, tissue = 0;
    double min_phi = 0;
  };
  auto narrow = [&](size_t lo_k, size_t hi_k, std::vector<Stencil>& o, Half& hs) {
    for (size_t k = lo_k; k < hi_k; ++k) {
      const uint32_t p = pairs_[k].first, qi = pairs_[k].second;
      const Vec3& xp = s.x[p];
      const Quad& q = s.quads[qi];
      {
        const Vec3 &c0 = s.x[q.p[0]], &c1 = s.x[q.p[1]], &c2 = s.x[q.p[2]], &c3 = s.x[q.p[3]];
        ++hs.candidates;
        const double rc = (cs.thickness >= 0 ? cs.thickness : radius[p]) + cs.margin;
        // Most listed pairs lie beyond r_c (the list holds r_c + skin): the distance to the corners'
        // bounding box is a lower bound of the distance to both triangles, so a box farther than r_c
        // (by 1e-6 relative, far above the rounding of either distance) cannot give a contact; a NaN
        // position fails the test and goes the full way. Skipping them changes no contact.
        {
          auto outside = [](double p, double a, double b, double c, double d) {
            const double lo = std::min(std::min(a, b), std::min(c, d));
            const double hi = std::max(std::max(a, b), std::max(c, d));
            return std::max(std::max(lo - p, p - hi), 0.0);
          };
          const double ox = outside(xp.x, c0.x, c1.x, c2.x, c3.x);
          const double oy = outside(xp.y, c0.y, c1.y, c2.y, c3.y);
          const double oz = outside(xp.z, c0.z, c1.z, c2.z, c3.z);
          if ((ox * ox + oy * oy) + oz * oz > (rc * rc) * (1 + 1e-6)) continue;
        }
        double wa[3], wb[3];
        const double da = closest_on_triangle(xp, c0, c1, c2, wa);
        const double db = closest_on_triangle(xp, c0, c2, c3, wb);
        const bool first = da <= db;
        const double d2 = first ? da : db;
        if (!(d2 < rc * rc) || !(d2 > 0)) continue;
        const double* w = first ? wa : wb;
        const uint32_t t1 = first ? q.p[1] : q.p[2], t2 = first ? q.p[2] : q.p[3];
        const Vec3 cp = first ? (c0 * w[0] + c1 * w[1]) + c2 * w[2] : (c0 * w[0] + c2 * w[1]) + c3 * w[2];
        const double dist = std::sqrt(d2);
        const Vec3 nrm = (xp - cp) / dist;
        if (!(im[p] > 0) && !(im[q.p[0]] > 0) && !(im[t1] > 0) && !(im[t2] > 0)) continue;
        Stencil sten;
        sten.n = 4;
        sten.p = {p, q.p[0], t1, t2, 0, 0};
        sten.g[0] = nrm;
        sten.g[1] = nrm * -w[0];
        sten.g[2] = nrm * -w[1];
        sten.g[3] = nrm * -w[2];
        sten.phi = dist - rc;
        sten.k = cs.stiffness;
        sten.c = cs.damping;
        o.push_back(sten);
        ++hs.tissue;
        hs.min_phi = std::min(hs.min_phi, sten.phi);
      }
    }
  };
  const size_t np = pairs_.size(), half = np / 2;
  Half h0, h1;
  if (par && par->threads() == 2 && np >= 256) {
    tail_.clear();
    par->run([&](int part) { part == 0 ? narrow(0, half, out.stencils, h0) : narrow(half, np, tail_, h1); });
    out.stencils.insert(out.stencils.end(), tail_.begin(), tail_.end());
  } else {
    narrow(0, half, out.stencils, h0);
    narrow(half, np, out.stencils, h1);
  }
  st.candidates += h0.candidates + h1.candidates;
  st.tissue += h0.tissue + h1.tissue;
  const double min_phi = std::min(h0.min_phi, h1.min_phi);
  st.min_phi = min_phi;
  if (stats) *stats = st;
}

SurfaceGaps surface_gaps(const State& s, const std::vector<uint16_t>& limb) {
  // Neighbourhoods from the ring-1 links, as the contact model excludes them.
  const size_t n = s.x.size();
  std::vector<std::vector<uint32_t>> nb(n);
  for (const Link& l : s.links) {
    if (!l.alive || l.ring != 1 || l.a == l.b) continue;
    nb[l.a].push_back(l.b);
    nb[l.b].push_back(l.a);
  }
  SurfaceGaps g{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (const Quad& q : s.quads) {
    if (!q.alive()) continue;
    for (uint32_t p = 0; p < n; ++p) {
      bool ex = false;
      for (uint32_t c : q.p) {
        ex = ex || c == p;
        for (uint32_t m : nb[p]) ex = ex || m == c;
      }
      if (ex) continue;
      double w[3];
      const double d2 = std::min(closest_on_triangle(s.x[p], s.x[q.p[0]], s.x[q.p[1]], s.x[q.p[2]], w),
                                 closest_on_triangle(s.x[p], s.x[q.p[0]], s.x[q.p[2]], s.x[q.p[3]], w));
      double& slot = limb[p] == q.limb ? g.same_limb : g.other_limb;
      slot = std::min(slot, std::sqrt(d2));
    }
  }
  return g;
}

}  // namespace sim
