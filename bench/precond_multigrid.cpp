// Aggregation multigrid for `staplesim bench precond`: see precond_multigrid.hpp.
#include "bench/precond_multigrid.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace bench::precond {

namespace {

using Trip = Eigen::Triplet<double>;

double nnz(const SpMat& m) { return static_cast<double>(m.nonZeros()); }

// Inverse 3 x 3 diagonal blocks of A (every node of a coarse level is free).
SpMat block_diag_inverse(const SpMat& A, int bs) {
  const Eigen::Index n = A.rows() / bs;
  std::vector<Trip> t;
  t.reserve(bs * bs * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::MatrixXd B(bs, bs);
    for (int r = 0; r < bs; ++r)
      for (int c = 0; c < bs; ++c) B(r, c) = A.coeff(bs * i + r, bs * i + c);
    const Eigen::MatrixXd Bi = B.ldlt().solve(Eigen::MatrixXd::Identity(bs, bs));
    for (int r = 0; r < bs; ++r)
      for (int c = 0; c < bs; ++c) t.emplace_back(bs * i + r, bs * i + c, Bi(r, c));
  }
  SpMat D(A.rows(), A.cols());
  D.setFromTriplets(t.begin(), t.end());
  return D;
}

double power_rho(const SpMat& A, const SpMat& Dinv, int its) {
  // Power iteration on D^-1 A from a fixed pseudo-random vector (an LCG; the constant vector is
  // nearly a rigid mode, poor in the top eigenvectors).
  Vec v(A.rows());
  uint64_t st = 88172645463325252ull;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    st = st * 6364136223846793005ull + 1442695040888963407ull;
    v[i] = static_cast<double>(st >> 11) * (1.0 / 9007199254740992.0) - 0.5;
  }
  double rho = 0;
  for (int it = 0; it < its; ++it) {
    const Vec u = Dinv * (A * v);
    rho = u.norm() / v.norm();
    v = u / u.norm();
  }
  return rho;
}

}  // namespace

Hierarchy::Hierarchy(const SpMat& A0, const SpMat& D0inv, std::vector<Grid> grids0, std::vector<double> pos0,
                     const HierarchyOptions& o) {
  lnnz_ = nnz(A0);
  lv_.emplace_back();
  lv_[0].A = A0;
  lv_[0].Dinv = D0inv;
  lv_[0].grids = std::move(grids0);
  lv_[0].dim = static_cast<size_t>(A0.rows());
  lv_[0].bs = 3;
  lv_[0].pos = std::move(pos0);
  lv_[0].rot_live.assign(lv_[0].dim / 3, 0);
  const int cbs = (o.rotations ? 6 : 3) + (o.checker ? 1 : 0);  // cb unknown last
  // Level-0 unit normals from the grid neighbours (for the checkerboard column).
  std::vector<double> nrm0(lv_[0].dim, 0.0);
  if (o.checker)
    for (const Grid& g : lv_[0].grids) {
      auto id = [&](int i, int j) {
        i = std::clamp(i, 0, g.rows - 1);
        j = ((j % g.cols) + g.cols) % g.cols;
        return g.node[static_cast<size_t>(i) * g.cols + j];
      };
      for (int i = 0; i < g.rows; ++i)
        for (int j = 0; j < g.cols; ++j) {
          const int p = id(i, j);
          if (p < 0) continue;
          int a = id(i + 1, j), b = id(i - 1, j), c = id(i, j + 1), d = id(i, j - 1);
          if (a < 0) a = p;
          if (b < 0) b = p;
          const double* x = lv_[0].pos.data();
          double u[3], v[3];
          for (int k = 0; k < 3; ++k) u[k] = x[3 * a + k] - x[3 * b + k], v[k] = x[3 * c + k] - x[3 * d + k];
          double nn[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
          const double l = std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
          for (int k = 0; k < 3; ++k) nrm0[3 * p + k] = nn[k] / l;
        }
    }
  while (static_cast<int>(lv_.size()) < o.max_levels && lv_.back().dim > o.coarsest_dofs) {
    Level& f = lv_.back();
    const int fbs = f.bs;
    Level c;
    c.bs = cbs;
    int nc = 0;
    std::vector<Trip> pt;
    for (const Grid& g : f.grids) {
      Grid cg;
      cg.rows = (g.rows + o.ai - 1) / o.ai;
      cg.cols = (g.cols + o.aj - 1) / o.aj;
      cg.node.assign(static_cast<size_t>(cg.rows) * cg.cols, -1);
      for (int i = 0; i < cg.rows; ++i)
        for (int j = 0; j < cg.cols; ++j) {
          int ch[16], chs[16], m = 0;
          for (int di = 0; di < o.ai; ++di)
            for (int dj = 0; dj < o.aj; ++dj) {
              const int fi = o.ai * i + di, fj = o.aj * j + dj;
              if (fi >= g.rows || fj >= g.cols) continue;
              const int fn = g.node[static_cast<size_t>(fi) * g.cols + fj];
              if (fn >= 0) {
                chs[m] = ((fi + fj) & 1) ? -1 : 1;
                ch[m++] = fn;
              }
            }
          if (m == 0) continue;
          const int id = nc++;
          cg.node[static_cast<size_t>(i) * cg.cols + j] = id;
          double cen[3] = {0, 0, 0};
          for (int q = 0; q < m; ++q)
            for (int k = 0; k < 3; ++k) cen[k] += f.pos[3 * ch[q] + k] / m;
          for (int k = 0; k < 3; ++k) c.pos.push_back(cen[k]);
          // Rotations are live with three children (not collinear on a grid) or a live child rotation.
          bool live = false;
          if (o.rotations) {
            live = m >= 3;
            for (int q = 0; q < m; ++q) live = live || (fbs >= 6 && f.rot_live[ch[q]]);
          }
          c.rot_live.push_back(live ? 1 : 0);
          for (int q = 0; q < m; ++q) {
            const int fn = ch[q];
            for (int k = 0; k < 3; ++k) pt.emplace_back(fbs * fn + k, cbs * id + k, 1.0);
            if (o.checker) {
              if (fbs == 3)
                for (int k = 0; k < 3; ++k) pt.emplace_back(3 * fn + k, cbs * id + cbs - 1, chs[q] * nrm0[3 * fn + k]);
              else
                pt.emplace_back(fbs * fn + fbs - 1, cbs * id + cbs - 1, 1.0);
            }
            if (!live) continue;
            const double d[3] = {f.pos[3 * fn] - cen[0], f.pos[3 * fn + 1] - cen[1], f.pos[3 * fn + 2] - cen[2]};
            // displacement w x d: rows (x, y, z), columns (wx, wy, wz) at cbs * id + 3.
            const int r0 = fbs * fn, c0 = cbs * id + 3;
            pt.emplace_back(r0 + 0, c0 + 1, d[2]);
            pt.emplace_back(r0 + 0, c0 + 2, -d[1]);
            pt.emplace_back(r0 + 1, c0 + 2, d[0]);
            pt.emplace_back(r0 + 1, c0 + 0, -d[2]);
            pt.emplace_back(r0 + 2, c0 + 0, d[1]);
            pt.emplace_back(r0 + 2, c0 + 1, -d[0]);
            if (fbs >= 6 && f.rot_live[fn])
              for (int k = 0; k < 3; ++k) pt.emplace_back(r0 + 3 + k, c0 + k, 1.0);
          }
        }
      c.grids.push_back(std::move(cg));
    }
    f.P = SpMat(static_cast<Eigen::Index>(f.dim), cbs * nc);
    f.P.setFromTriplets(pt.begin(), pt.end());
    double psmooth = 0;  // setup entries of the prolongator smoothing
    if (o.smooth_p > 0) {
      // Smoothed aggregation: P = (I - omega D^-1 A)^k P_tent, omega = 4 / (3 rho(D^-1 A)).
      const double rho = power_rho(f.A, f.Dinv, o.power_iterations);
      psmooth += o.power_iterations * (nnz(f.A) + nnz(f.Dinv) + 3.0 * f.dim);
      const double om = 4.0 / (3.0 * rho);
      for (int k = 0; k < o.smooth_p; ++k) {
        const double prow = nnz(f.P) / static_cast<double>(f.dim);
        SpMat DA = f.Dinv * f.A;
        f.P = SpMat(f.P - om * SpMat(DA * f.P));
        f.P.prune(0.0);
        psmooth += prow * (nnz(f.A) + nnz(f.Dinv));
      }
    }
    f.Pt = f.P.transpose();
    c.A = SpMat(f.Pt * f.A * f.P);
    // Dead rotation dofs (no P column) get an identity row so A_c stays definite.
    for (int q = 0; q < nc; ++q)
      if (o.rotations && !c.rot_live[q])
        for (int k = 3; k < 6; ++k) c.A.coeffRef(cbs * q + k, cbs * q + k) = 1;
    c.A.makeCompressed();
    // Galerkin cost: with piecewise-constant P every coarse block is a sum of fine blocks (one add
    // per fine entry); with rotation columns about (entries per P row) multiply-adds per fine entry,
    // twice (A P, then P^T (A P)).
    const double prow = nnz(f.P) / static_cast<double>(f.dim);
    setup_ += (cbs == 3 && fbs == 3 && o.smooth_p == 0 ? nnz(f.A) : 2 * prow * nnz(f.A)) + psmooth;
    c.Dinv = block_diag_inverse(c.A, cbs);
    setup_ += 4 * nnz(c.Dinv);
    c.dim = static_cast<size_t>(cbs * nc);
    lv_.push_back(std::move(c));
  }
  for (Level& L : lv_) {
    if (o.power_iterations > 0) {
      L.rho = power_rho(L.A, L.Dinv, o.power_iterations);
      rho_work_ += o.power_iterations * (nnz(L.A) + nnz(L.Dinv) + 3.0 * L.dim);
    } else {
      // Upper bound ||D^-1 A||_inf: one pass, each entry of A times a block row of D^-1.
      const SpMat DA = L.Dinv * L.A;
      Vec rs = Vec::Zero(DA.rows());
      for (Eigen::Index j = 0; j < DA.outerSize(); ++j)
        for (SpMat::InnerIterator it(DA, j); it; ++it) rs[it.row()] += std::abs(it.value());
      L.rho = rs.maxCoeff();
      rho_work_ += L.bs * nnz(L.A);
    }
  }
  setup_ += rho_work_;
  if (std::getenv("STAPLESIM_PRECOND_DEBUG"))
    for (size_t l = 0; l < lv_.size(); ++l) std::fprintf(stderr, "    level %zu: %zu dofs, nnz %ld, rho %.3f\n", l, lv_[l].dim, static_cast<long>(lv_[l].A.nonZeros()), lv_[l].rho);
  ldlt_ = std::make_unique<Eigen::SimplicialLDLT<SpMat>>(lv_.back().A);
  // Sparse LDL^T: about sum_j c_j^2 multiply-adds for column counts c_j of L.
  const SpMat& Lf = ldlt_->matrixL();
  for (Eigen::Index j = 0; j < Lf.outerSize(); ++j) {
    double cj = 0;
    for (SpMat::InnerIterator it(Lf, j); it; ++it) cj += 1;
    factor_ += cj * cj;
  }
  setup_ += factor_;
}

void Hierarchy::replace_fine(const SpMat& A0, const SpMat& D0inv, int rho_its) {
  lv_[0].A = A0;
  lv_[0].Dinv = D0inv;
  if (rho_its > 0) lv_[0].rho = power_rho(A0, D0inv, rho_its);
}

Vec Hierarchy::coarse_solve(const Vec& r, Work& w) const {
  w.entries += 2 * nnz(ldlt_->matrixL()) + 2.0 * static_cast<double>(r.size());
  return ldlt_->solve(r);
}

Vec Hierarchy::smooth(size_t l, const Vec& r, Work& w) const {
  const Level& L = lv_[l];
  const double n = static_cast<double>(L.dim);
  if (sm_.kind == Smoother::Jacobi) {
    const double om = std::min(1.0, 1.0 / L.rho);
    Vec d = om * (L.Dinv * r);
    Vec x = d;
    Vec rr = r;
    w.entries += nnz(L.Dinv) + n;
    for (int s = 1; s < sm_.degree; ++s) {
      rr -= L.A * d;
      d = om * (L.Dinv * rr);
      x += d;
      w.entries += nnz(L.A) + nnz(L.Dinv) + 3 * n;
    }
    return x;
  }
  // Chebyshev (Saad, Iterative Methods, Alg. 12.1, preconditioned by D), from a zero start.
  const double hi = sm_.safety * L.rho, lo = hi / sm_.alpha;
  const double theta = 0.5 * (hi + lo), delta = 0.5 * (hi - lo), sigma = theta / delta;
  double rho_old = 1 / sigma;
  Vec d = (1 / theta) * (L.Dinv * r);
  Vec x = d;
  Vec rr = r;
  w.entries += nnz(L.Dinv) + n;
  for (int k = 1; k < sm_.degree; ++k) {
    rr -= L.A * d;
    const double rho_new = 1 / (2 * sigma - rho_old);
    d = (rho_new * rho_old) * d + (2 * rho_new / delta) * (L.Dinv * rr);
    x += d;
    rho_old = rho_new;
    w.entries += nnz(L.A) + nnz(L.Dinv) + 4 * n;
  }
  return x;
}

Vec Hierarchy::cycle(size_t l, const Vec& r, Work& w) const {
  if (l + 1 == lv_.size()) return coarse_solve(r, w);
  const Level& L = lv_[l];
  const double n = static_cast<double>(L.dim);
  Vec x = smooth(l, r, w);
  Vec rc = L.Pt * Vec(r - L.A * x);
  w.entries += nnz(L.A) + nnz(L.P) + n;
  const bool inner = cycle_ == Cycle::K && l + 2 < lv_.size();
  const Vec ec = inner ? kinner(l + 1, rc, w) : cycle(l + 1, rc, w);
  x += L.P * ec;
  x += smooth(l, Vec(r - L.A * x), w);
  w.entries += 2 * nnz(L.P) + nnz(L.A) + 2 * n;
  return x;
}

// Two flexible-CG iterations on A_l e = r from zero, preconditioned by the cycle at level l
// (Notay and Vassilevski 2008, the K-cycle without the adaptive skip of the second iteration).
Vec Hierarchy::kinner(size_t l, const Vec& r, Work& w) const {
  const Level& L = lv_[l];
  const double n = static_cast<double>(L.dim);
  const Vec c = cycle(l, r, w);
  const Vec v = L.A * c;
  const double rho1 = c.dot(v), alpha1 = c.dot(r);
  const Vec r1 = r - (alpha1 / rho1) * v;
  const Vec d = cycle(l, r1, w);
  const Vec q = L.A * d;
  const double gamma = d.dot(v), beta = d.dot(q), alpha2 = d.dot(r1);
  const double rho2 = beta - gamma * gamma / rho1;
  w.entries += 2 * nnz(L.A) + 9 * n;
  return (alpha1 / rho1 - gamma * alpha2 / (rho1 * rho2)) * c + (alpha2 / rho2) * d;
}

Vec Hierarchy::additive(const Vec& r, Work& w) const {
  const Level& L = lv_[0];
  w.entries += nnz(L.Dinv) + 2 * nnz(L.P) + static_cast<double>(L.dim);
  return Vec(L.Dinv * r + L.P * coarse_solve(Vec(L.Pt * r), w));
}

int pcg(const SpMat& A, const Vec& b, const Vec& x0, const Prec& prec, double lim, bool flexible, Work& w, int max_it,
        Vec* x_out) {
  const double n = static_cast<double>(b.size()), an = nnz(A);
  Vec x = x0;
  Vec r = b - A * x;
  w.entries += an + n;
  int it = 0;
  if (r.squaredNorm() < lim) {
    if (x_out) *x_out = x;
    return 0;
  }
  Vec z = prec(r, w);
  Vec p = z;
  double rz = r.dot(z);
  w.entries += 2 * n;
  while (it < max_it) {
    const Vec q = A * p;
    const double pq = p.dot(q);
    const double al = (flexible ? p.dot(r) : rz) / pq;
    x += al * p;
    r -= al * q;
    w.entries += an + 5 * n + (flexible ? n : 0);
    if (r.squaredNorm() < lim) break;
    z = prec(r, w);
    double beta;
    if (flexible) {
      beta = -z.dot(q) / pq;
    } else {
      const double rz1 = r.dot(z);
      beta = rz1 / rz;
      rz = rz1;
    }
    p = z + beta * p;
    w.entries += 3 * n;
    ++it;
  }
  if (x_out) *x_out = x;
  return it;
}

}  // namespace bench::precond
