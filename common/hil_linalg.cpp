// The C API of hil_linalg.h on Eigen 3.4. Matrices are capped at
// HIL_LA_MAX x HIL_LA_MAX at compile time, so Eigen keeps them on the stack
// and nothing here calls malloc in a control loop.
#include "common/hil_linalg.h"

#include <Eigen/Dense>
#include <cmath>

namespace
{

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, HIL_LA_MAX, HIL_LA_MAX>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, HIL_LA_MAX, 1>;
using RowMajorMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
using RowMajorOut = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
using VecMap = Eigen::Map<const Eigen::VectorXd>;
using VecOut = Eigen::Map<Eigen::VectorXd>;
using Svd = Eigen::JacobiSVD<Mat>;

// Reciprocal condition below which hil_la_solve calls A singular (the header's 1e-14).
constexpr double kSolveRcondMin = 1e-14;

bool size_ok(int k) { return k >= 1 && k <= HIL_LA_MAX; }

bool finite(const double *p, int count)
{
    for (int i = 0; i < count; i++)
        if (!std::isfinite(p[i]))
            return false;
    return true;
}

bool matrix_ok(int m, int n, const double *A) { return size_ok(m) && size_ok(n) && A && finite(A, m * n); }

Mat load(int m, int n, const double *A) { return RowMajorMap(A, m, n); }

// Singular values at or below this are zero to working precision (the
// usual pseudo-inverse cutoff, as in numpy.linalg.pinv).
double sv_cutoff(const Svd &svd, int m, int n)
{
    double smax = svd.singularValues().size() ? svd.singularValues()(0) : 0.0;
    return smax * std::max(m, n) * Eigen::NumTraits<double>::epsilon();
}

// The filter factors s_i / (s_i^2 + lambda^2) of damped least squares,
// 1 / s_i at lambda = 0; zero for numerically zero s_i.
Vec dls_factors(const Svd &svd, int m, int n, double lambda)
{
    const auto &s = svd.singularValues();
    double cut = sv_cutoff(svd, m, n);
    Vec f(s.size());
    for (Eigen::Index i = 0; i < s.size(); i++)
        f(i) = s(i) > cut ? s(i) / (s(i) * s(i) + lambda * lambda) : 0.0;
    return f;
}

} // namespace

extern "C" int hil_la_lstsq(int m, int n, const double *A, const double *b, double *x)
{
    if (!matrix_ok(m, n, A) || m < n || !b || !x || !finite(b, m))
        return HIL_LA_EINVAL;
    Eigen::CompleteOrthogonalDecomposition<Mat> cod(load(m, n, A));
    if (cod.rank() < n)
        return HIL_LA_ESINGULAR;
    Vec sol = cod.solve(Vec(VecMap(b, m)));
    if (!sol.allFinite())
        return HIL_LA_ESINGULAR;
    VecOut(x, n) = sol;
    return 0;
}

extern "C" int hil_la_solve(int n, const double *A, const double *b, double *x)
{
    if (!matrix_ok(n, n, A) || !b || !x || !finite(b, n))
        return HIL_LA_EINVAL;
    Eigen::PartialPivLU<Mat> lu(load(n, n, A));
    // The estimate is NaN for an exactly singular A (0/0 inside): "not >=" catches it.
    double rcond = lu.rcond();
    if (!(rcond >= kSolveRcondMin))
        return HIL_LA_ESINGULAR;
    Vec sol = lu.solve(Vec(VecMap(b, n)));
    if (!sol.allFinite())
        return HIL_LA_ESINGULAR;
    VecOut(x, n) = sol;
    return 0;
}

extern "C" int hil_la_posdef(int n, const double *A)
{
    if (!matrix_ok(n, n, A))
        return 0;
    Eigen::LLT<Mat> llt(load(n, n, A));
    return llt.info() == Eigen::Success ? 1 : 0;
}

extern "C" int hil_la_singular_values(int m, int n, const double *A, double *s)
{
    if (!matrix_ok(m, n, A) || !s)
        return HIL_LA_EINVAL;
    Svd svd(load(m, n, A));
    VecOut(s, std::min(m, n)) = svd.singularValues();
    return 0;
}

extern "C" double hil_la_cond(int m, int n, const double *A)
{
    if (!matrix_ok(m, n, A))
        return NAN;
    Svd svd(load(m, n, A));
    const auto &s = svd.singularValues();
    double smin = s(s.size() - 1);
    if (!(smin > 0.0))
        return INFINITY;
    return s(0) / smin;
}

extern "C" int hil_la_dls(int m, int n, const double *A, const double *b, double lambda, double *x)
{
    if (!matrix_ok(m, n, A) || !b || !x || !finite(b, m) || !std::isfinite(lambda) || lambda < 0.0)
        return HIL_LA_EINVAL;
    Svd svd(load(m, n, A), Eigen::ComputeThinU | Eigen::ComputeThinV);
    Vec f = dls_factors(svd, m, n, lambda);
    // x = V diag(f) U^T b
    Vec sol = svd.matrixV() * f.cwiseProduct(svd.matrixU().transpose() * Vec(VecMap(b, m)));
    VecOut(x, n) = sol;
    return 0;
}

extern "C" int hil_la_pinv_damped(int m, int n, const double *A, double lambda, double *A_pinv)
{
    if (!matrix_ok(m, n, A) || !A_pinv || !std::isfinite(lambda) || lambda < 0.0)
        return HIL_LA_EINVAL;
    Svd svd(load(m, n, A), Eigen::ComputeThinU | Eigen::ComputeThinV);
    Vec f = dls_factors(svd, m, n, lambda);
    // A^+ = V diag(f) U^T, n x m
    Mat P = svd.matrixV() * f.asDiagonal() * svd.matrixU().transpose();
    RowMajorOut(A_pinv, n, m) = P;
    return 0;
}
