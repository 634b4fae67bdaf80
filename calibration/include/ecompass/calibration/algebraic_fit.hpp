// Algebraic (linear least-squares) fits of a sphere and of an ellipsoid to 3-D points.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace ecompass::calibration {

// An ellipsoid {x : |W (x - center)| = 1} with W symmetric positive definite.
struct UnitEllipsoid {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d w_unit = Eigen::Matrix3d::Identity();
};

// Linear sphere fit |x|^2 = 2 c.x + (r^2 - |c|^2). Needs >= 4 non-coplanar points.
std::optional<UnitEllipsoid> fit_sphere_linear(const std::vector<Eigen::Vector3d>& points);

// Ellipsoid-specific fit of the general quadric
//   a x^2 + b y^2 + c z^2 + 2f yz + 2g xz + 2h xy + 2p x + 2q y + 2r z + d = 0
// after Q. Li and J. G. Griffiths, "Least squares ellipsoid specific fitting", Proc. GMAP 2004:
// minimise the algebraic residual subject to k J - I^2 = 1 with k = 4 (I = a+b+c,
// J = ab+bc+ca-f^2-g^2-h^2), which admits only ellipsoids whose shortest semi-axis is at least
// half the longest (true of any plausible soft iron). Data are centred and scaled first for
// conditioning. Returns nullopt when no ellipsoid satisfies the constraint.
std::optional<UnitEllipsoid> fit_ellipsoid_li_griffiths(const std::vector<Eigen::Vector3d>& points);

}  // namespace ecompass::calibration

namespace ecompass::calibration {

// Linear fit from the dot-product invariance with gravity: the calibrated field's vertical
// component is the same in every orientation, d_i^T W (m_i - b) = sin(dip), which is linear and
// homogeneous in (W, W b, sin dip) (cf. X. Li and Z. Li, "A new calibration method for tri-axial
// field sensors in strap-down navigation systems", Meas. Sci. Technol. 23, 2012). Solved as the
// smallest eigenvector of the scatter matrix, then scaled so that mean |W (m - b)| = 1. This is
// the first guess that lets the refinement find the right minimum when orientations cover only a
// band of the sphere. `down` holds unit gravity directions (NaN entries are skipped).
std::optional<UnitEllipsoid> fit_dot_product_linear(const std::vector<Eigen::Vector3d>& points,
                                                    const std::vector<Eigen::Vector3d>& down);

}  // namespace ecompass::calibration
