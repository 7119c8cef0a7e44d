#pragma once
/// Terrain (DESIGN §3): a height map z_g(x, y) with its normal and the tangents used by (9), (10),
/// forbidden strips (ditches, (11)) and allowed convex regions (half-spaces, after (11)).
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "caravan/model/lie.hpp"

namespace caravan {

/// A horizontal point or direction (x, y), world frame [m].
using Vec2 = Eigen::Vector2d;
/// A 3 x 2 matrix: the derivative of a world 3-vector with respect to (x, y).
using Mat32 = Eigen::Matrix<double, 3, 2>;

/// Constructors and Validate() throw std::invalid_argument naming the offending value (these objects
/// are built from user input); Height() and Evaluate() never allocate.

/// Local geometry of the ground under (x, y), with derivatives with respect to (x, y).
struct TerrainPoint {
  double z = 0.0;                        ///< z_g(x, y) [m]
  Vec2 dz = Vec2::Zero();                ///< (dz/dx, dz/dy)
  Vec3 normal = Vec3::UnitZ();           ///< n_g: unit, pointing up
  Vec3 t_xz = Vec3::UnitX();             ///< t_g^xz: unit tangent in the xz-plane, +x direction
  Vec3 t_yz = Vec3::UnitY();             ///< t_g^yz: unit tangent in the yz-plane, +y direction
  Mat32 dnormal = Mat32::Zero();         ///< d n_g / d(x, y)
  Mat32 dt_xz = Mat32::Zero();           ///< d t_xz / d(x, y)
  Mat32 dt_yz = Mat32::Zero();           ///< d t_yz / d(x, y)
};

/// A 2.5D height map. Implementations must be C1 in (x, y) so that the normals are continuous.
class HeightMap {
 public:
  virtual ~HeightMap() = default;
  /// z_g(x, y): the ground height under the world point (x, y) [m].
  virtual double Height(double x, double y) const = 0;
  /// Fills height, gradient, normal, tangents and their derivatives at (x, y).
  virtual void Evaluate(double x, double y, TerrainPoint& out) const = 0;
  /// "flat", "ramp" or "heightfield".
  virtual std::string Kind() const = 0;
};

/// z_g = height.
class FlatTerrain final : public HeightMap {
 public:
  /// Flat ground at z = `height` [m]; throws std::invalid_argument unless finite.
  explicit FlatTerrain(double height = 0.0);
  /// The constant height [m].
  double Height(double, double) const override { return height_; }
  void Evaluate(double x, double y, TerrainPoint& out) const override;
  std::string Kind() const override { return "flat"; }
  /// The height [m].
  double height() const { return height_; }

 private:
  double height_;
};

/// The logistic ramp (17): z_g = base + H / (1 + exp(-4 kappa (x - x_g) / H)); slope kappa at x_g.
/// H > 0; kappa, x_g, base finite. Overflow-free for any finite x.
class RampTerrain final : public HeightMap {
 public:
  /// H = `height_H` [m] (> 0), kappa = `slope_kappa` (the slope dz/dx at the centre, dimensionless), x_g =
  /// `center_x_g` [m], `base` the height far below the ramp [m]. Throws std::invalid_argument naming a bad
  /// value.
  RampTerrain(double height_H, double slope_kappa, double center_x_g, double base = 0.0);
  /// z_g(x, y) of (17) [m] (independent of y).
  double Height(double x, double y) const override;
  void Evaluate(double x, double y, TerrainPoint& out) const override;
  std::string Kind() const override { return "ramp"; }
  /// H [m].
  double H() const { return H_; }
  /// kappa: the slope at the centre.
  double kappa() const { return kappa_; }
  /// x_g [m].
  double x_g() const { return x_g_; }
  /// Height far below the ramp [m].
  double base() const { return base_; }

 private:
  double H_, kappa_, x_g_, base_;
};

/// Heights sampled on a regular grid (row-major, `heights[iy * nx + ix]` at
/// (origin.x + ix * spacing, origin.y + iy * spacing)), interpolated C1 (bicubic, Catmull-Rom);
/// outside the grid the border value is held. The ghost nodes beyond the border mirror the inner
/// ones, so the slope across the border is zero and holding the border value keeps the map C1.
/// spacing > 0, nx, ny >= 2, heights.size() == nx * ny, all values finite.
class HeightFieldTerrain final : public HeightMap {
 public:
  /// See the class comment for the layout of `heights` [m]; throws std::invalid_argument naming a bad value.
  HeightFieldTerrain(Vec2 origin, double spacing, int nx, int ny, std::vector<double> heights);
  /// The bicubic interpolation at (x, y) [m].
  double Height(double x, double y) const override;
  void Evaluate(double x, double y, TerrainPoint& out) const override;
  std::string Kind() const override { return "heightfield"; }
  /// World (x, y) of sample (0, 0) [m].
  const Vec2& origin() const { return origin_; }
  /// Grid spacing in x and y [m].
  double spacing() const { return spacing_; }
  /// Samples along x.
  int nx() const { return nx_; }
  /// Samples along y.
  int ny() const { return ny_; }
  /// nx * ny heights [m], row-major (`heights[iy * nx + ix]`).
  const std::vector<double>& heights() const { return heights_; }

 private:
  Vec2 origin_;
  double spacing_;
  int nx_, ny_;
  std::vector<double> heights_;
};

/// A forbidden strip of width d centred on the line a x + b y + c = 0 (paper Fig. 4, (11)).
struct Ditch {
  ///@{
  /// Line coefficients of a x + b y + c = 0 (world x, y [m]); (a, b) != 0, need not be unit.
  double a = 1.0, b = 0.0, c = 0.0;  ///< line coefficients; (a, b) != 0
  ///@}
  double width = 0.1;                ///< d_j [m]
  /// (11): d/2 - |a x + b y + c| / sqrt(a^2 + b^2); > 0 inside the ditch.
  double Constraint(double x, double y) const;
  /// Gradient of Constraint with respect to (x, y) (one-sided at the centre line).
  Vec2 ConstraintGradient(double x, double y) const;
  /// True when the world point (x, y) lies strictly inside the strip.
  bool Contains(double x, double y) const { return Constraint(x, y) > 0.0; }
  /// Throws std::invalid_argument unless a, b, c are finite, (a, b) != 0 and width > 0.
  void Validate() const;
};

/// a . p + b <= 0 (p a world point).
struct HalfSpace {
  /// Outward normal of the face (world, need not be unit).
  Vec3 a = Vec3::UnitX();
  /// Offset [m times |a|]: the face is a . p + b = 0.
  double b = 0.0;
};

/// An allowed region (a stepping stone): the intersection of half-spaces.
struct ConvexRegion {
  /// The faces, all of which a point inside satisfies.
  std::vector<HalfSpace> faces;
  /// max_j (a_j . p + b_j) / |a_j|: <= 0 inside; the distance to the boundary's supporting plane.
  /// -infinity when there are no faces.
  double SignedDistance(const Vec3& p) const;
  /// Gradient of SignedDistance (that of the active face).
  Vec3 SignedDistanceGradient(const Vec3& p) const;
  /// True when p (world [m]) is inside or on the boundary.
  bool Contains(const Vec3& p) const { return SignedDistance(p) <= 0.0; }
  /// Throws std::invalid_argument unless there is a face and every a_j != 0 and a_j, b_j are finite.
  void Validate() const;
};

/// Everything the controller and the simulator know about the ground.
struct Terrain {
  /// The ground height z_g (never null; shared, immutable, so copies of a Terrain are cheap).
  std::shared_ptr<const HeightMap> height = std::make_shared<FlatTerrain>(0.0);
  /// Forbidden strips (11): no stance foot inside any of them.
  std::vector<Ditch> ditches;
  /// When not empty, a stance foot must be inside at least one region.
  std::vector<ConvexRegion> allowed_regions;

  /// True when the world point (x, y) is inside some ditch.
  bool InsideAnyDitch(double x, double y) const;
  /// True when there are no regions or p is inside one of them.
  bool InsideAllowedRegion(const Vec3& p) const;
  /// Index of the region whose SignedDistance at p is smallest (-1 when there are none).
  int NearestRegion(const Vec3& p) const;
  /// Validates the height map (not null), every ditch and every region; the message names the index.
  void Validate() const;
};

}  // namespace caravan
