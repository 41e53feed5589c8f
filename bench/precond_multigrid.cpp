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
SpMat block_diag_inverse(const SpMat& A) {
  const Eigen::Index n = A.rows() / 3;
  std::vector<Trip> t;
  t.reserve(9 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Matrix3d B;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) B(r, c) = A.coeff(3 * i + r, 3 * i + c);
    const Eigen::Matrix3d Bi = B.inverse();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) t.emplace_back(3 * i + r, 3 * i + c, Bi(r, c));
  }
  SpMat D(A.rows(), A.cols());
  D.setFromTriplets(t.begin(), t.end());
  return D;
}

}  // namespace

Hierarchy::Hierarchy(const SpMat& A0, const SpMat& D0inv, std::vector<Grid> grids0, const HierarchyOptions& o) {
  lnnz_ = nnz(A0);
  lv_.emplace_back();
  lv_[0].A = A0;
  lv_[0].Dinv = D0inv;
  lv_[0].grids = std::move(grids0);
  lv_[0].dim = static_cast<size_t>(A0.rows());
  while (static_cast<int>(lv_.size()) < o.max_levels && lv_.back().dim > o.coarsest_dofs) {
    Level& f = lv_.back();
    Level c;
    int nc = 0;
    std::vector<Trip> pt;
    for (const Grid& g : f.grids) {
      Grid cg;
      cg.rows = (g.rows + 1) / 2;
      cg.cols = (g.cols + 1) / 2;
      cg.node.assign(static_cast<size_t>(cg.rows) * cg.cols, -1);
      for (int i = 0; i < cg.rows; ++i)
        for (int j = 0; j < cg.cols; ++j) {
          int id = -1;
          for (int di = 0; di < 2; ++di)
            for (int dj = 0; dj < 2; ++dj) {
              const int fi = 2 * i + di, fj = 2 * j + dj;
              if (fi >= g.rows || fj >= g.cols) continue;
              const int fn = g.node[static_cast<size_t>(fi) * g.cols + fj];
              if (fn < 0) continue;
              if (id < 0) id = nc++;
              for (int k = 0; k < 3; ++k) pt.emplace_back(3 * fn + k, 3 * id + k, 1.0);
            }
          cg.node[static_cast<size_t>(i) * cg.cols + j] = id;
        }
      c.grids.push_back(std::move(cg));
    }
    f.P = SpMat(static_cast<Eigen::Index>(f.dim), 3 * nc);
    f.P.setFromTriplets(pt.begin(), pt.end());
    f.Pt = f.P.transpose();
    // Galerkin: with piecewise-constant P every coarse block is a sum of fine blocks (one add per
    // fine entry).
    c.A = SpMat(f.Pt * f.A * f.P);
    c.A.makeCompressed();
    setup_ += nnz(f.A);
    c.Dinv = block_diag_inverse(c.A);
    setup_ += 4 * nnz(c.Dinv);
    c.dim = static_cast<size_t>(3 * nc);
    lv_.push_back(std::move(c));
  }
  for (Level& L : lv_) {  // power iteration on D^-1 A from a fixed start
    // Start: a fixed pseudo-random vector (an LCG; the constant vector is nearly a rigid mode,
    // poor in the top eigenvectors).
    Vec v(static_cast<Eigen::Index>(L.dim));
    uint64_t st = 88172645463325252ull;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      st = st * 6364136223846793005ull + 1442695040888963407ull;
      v[i] = static_cast<double>(st >> 11) * (1.0 / 9007199254740992.0) - 0.5;
    }
    for (int it = 0; it < o.power_iterations; ++it) {
      const Vec u = L.Dinv * (L.A * v);
      L.rho = u.norm() / v.norm();
      v = u / u.norm();
    }
    rho_work_ += o.power_iterations * (nnz(L.A) + nnz(L.Dinv) + 3.0 * L.dim);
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

int pcg(const SpMat& A, const Vec& b, const Vec& x0, const Prec& prec, double lim, bool flexible, Work& w) {
  const double n = static_cast<double>(b.size()), an = nnz(A);
  Vec x = x0;
  Vec r = b - A * x;
  w.entries += an + n;
  int it = 0;
  if (r.squaredNorm() < lim) return 0;
  Vec z = prec(r, w);
  Vec p = z;
  double rz = r.dot(z);
  w.entries += 2 * n;
  while (it < 1000) {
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
  return it;
}

}  // namespace bench::precond
