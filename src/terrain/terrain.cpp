#include "caravan/terrain/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace caravan {
namespace {

/// Throws std::invalid_argument("<where>: <field> = <value> <must>") unless ok.
void Require(bool ok, const char* where, const std::string& field, double value,
             const std::string& must) {
  if (ok) return;
  std::ostringstream msg;
  msg << where << ": " << field << " = " << value << " " << must;
  throw std::invalid_argument(msg.str());
}

void RequireFinite(const char* where, const std::string& field, double value) {
  Require(std::isfinite(value), where, field, value, "must be finite");
}

/// u = v / |v| and du = d(v / |v|) = (I - u u^T) dv / |v|.
void Normalize(const Vec3& v, const Mat32& dv, Vec3& u, Mat32& du) {
  const double inv_norm = 1.0 / v.norm();
  u = v * inv_norm;
  du.noalias() = inv_norm * (dv - u * (u.transpose() * dv));
}

/// Fills `out` from z and its first and second partial derivatives at one point.
void FillGeometry(double z, double zx, double zy, double zxx, double zxy, double zyy,
                  TerrainPoint& out) {
  out.z = z;
  out.dz = Vec2(zx, zy);
  Mat32 dv;
  dv << -zxx, -zxy, -zxy, -zyy, 0.0, 0.0;
  Normalize(Vec3(-zx, -zy, 1.0), dv, out.normal, out.dnormal);
  dv << 0.0, 0.0, 0.0, 0.0, zxx, zxy;
  Normalize(Vec3(1.0, 0.0, zx), dv, out.t_xz, out.dt_xz);
  dv << 0.0, 0.0, 0.0, 0.0, zxy, zyy;
  Normalize(Vec3(0.0, 1.0, zy), dv, out.t_yz, out.dt_yz);
}

/// The logistic sigma(u) = 1 / (1 + exp(-u)) and 1 - sigma(u), without overflow for any u.
void Logistic(double u, double& sigma, double& one_minus_sigma) {
  const double e = std::exp(-std::abs(u));  // in (0, 1]
  const double small = e / (1.0 + e);
  const double large = 1.0 / (1.0 + e);
  sigma = u >= 0.0 ? large : small;
  one_minus_sigma = u >= 0.0 ? small : large;
}

/// Catmull-Rom weights of the four nodes around t in [0, 1] and their first and second derivatives.
struct CubicWeights {
  double w[4], dw[4], ddw[4];
  explicit CubicWeights(double t) {
    const double t2 = t * t, t3 = t2 * t;
    w[0] = 0.5 * (-t + 2.0 * t2 - t3);
    w[1] = 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3);
    w[2] = 0.5 * (t + 4.0 * t2 - 3.0 * t3);
    w[3] = 0.5 * (-t2 + t3);
    dw[0] = 0.5 * (-1.0 + 4.0 * t - 3.0 * t2);
    dw[1] = 0.5 * (-10.0 * t + 9.0 * t2);
    dw[2] = 0.5 * (1.0 + 8.0 * t - 9.0 * t2);
    dw[3] = 0.5 * (-2.0 * t + 3.0 * t2);
    ddw[0] = 0.5 * (4.0 - 6.0 * t);
    ddw[1] = 0.5 * (-10.0 + 18.0 * t);
    ddw[2] = 0.5 * (8.0 - 18.0 * t);
    ddw[3] = 0.5 * (-2.0 + 6.0 * t);
  }
};

/// Where a coordinate falls on one grid axis: cell index, local t and whether it is inside the grid.
struct AxisCell {
  int cell;
  double t;
  bool inside;
  AxisCell(double coordinate, double origin, double spacing, int n) {
    const double u = (coordinate - origin) / spacing;
    const double last = static_cast<double>(n - 1);
    inside = u >= 0.0 && u <= last;  // false for NaN too
    const double clamped = inside ? u : (u > last ? last : 0.0);  // outside: hold the border
    cell = std::min(static_cast<int>(clamped), n - 2);
    t = clamped - cell;
  }
};

/// Grid index with mirrored ghost nodes: -1 -> 1 and n -> n - 2.
int Mirror(int i, int n) { return i < 0 ? -i : (i > n - 1 ? 2 * (n - 1) - i : i); }

}  // namespace

FlatTerrain::FlatTerrain(double height) : height_(height) {
  RequireFinite("FlatTerrain", "height", height);
}

void FlatTerrain::Evaluate(double, double, TerrainPoint& out) const {
  FillGeometry(height_, 0.0, 0.0, 0.0, 0.0, 0.0, out);
}

RampTerrain::RampTerrain(double height_H, double slope_kappa, double center_x_g, double base)
    : H_(height_H), kappa_(slope_kappa), x_g_(center_x_g), base_(base) {
  Require(std::isfinite(height_H) && height_H > 0.0, "RampTerrain", "height_H", height_H,
          "must be positive and finite");
  RequireFinite("RampTerrain", "slope_kappa", slope_kappa);
  RequireFinite("RampTerrain", "center_x_g", center_x_g);
  RequireFinite("RampTerrain", "base", base);
}

double RampTerrain::Height(double x, double) const {
  double sigma, one_minus_sigma;
  Logistic(4.0 * kappa_ * (x - x_g_) / H_, sigma, one_minus_sigma);
  return base_ + H_ * sigma;  // (17) logistic ramp
}

void RampTerrain::Evaluate(double x, double, TerrainPoint& out) const {
  double sigma, one_minus_sigma;
  const double du_dx = 4.0 * kappa_ / H_;
  Logistic(du_dx * (x - x_g_), sigma, one_minus_sigma);
  const double dsigma = sigma * one_minus_sigma;            // sigma' = sigma (1 - sigma)
  const double ddsigma = dsigma * (one_minus_sigma - sigma);  // sigma'' = sigma' (1 - 2 sigma)
  // (17) logistic ramp z = base + H sigma(4 kappa (x - x_g) / H) and its x-derivatives
  FillGeometry(base_ + H_ * sigma, H_ * du_dx * dsigma, 0.0, H_ * du_dx * du_dx * ddsigma, 0.0, 0.0,
               out);
}

HeightFieldTerrain::HeightFieldTerrain(Vec2 origin, double spacing, int nx, int ny,
                                       std::vector<double> heights)
    : origin_(origin), spacing_(spacing), nx_(nx), ny_(ny), heights_(std::move(heights)) {
  const char* where = "HeightFieldTerrain";
  RequireFinite(where, "origin.x", origin.x());
  RequireFinite(where, "origin.y", origin.y());
  Require(std::isfinite(spacing) && spacing > 0.0, where, "spacing", spacing,
          "must be positive and finite");
  Require(nx >= 2, where, "nx", nx, "must be >= 2");
  Require(ny >= 2, where, "ny", ny, "must be >= 2");
  const double expected = static_cast<double>(nx) * static_cast<double>(ny);
  Require(static_cast<double>(heights_.size()) == expected, where, "heights.size()",
          static_cast<double>(heights_.size()),
          "must equal nx * ny = " + std::to_string(static_cast<long long>(expected)));
  for (std::size_t i = 0; i < heights_.size(); ++i) {
    RequireFinite(where, "heights[" + std::to_string(i) + "]", heights_[i]);
  }
}

double HeightFieldTerrain::Height(double x, double y) const {
  const AxisCell cx(x, origin_.x(), spacing_, nx_), cy(y, origin_.y(), spacing_, ny_);
  const CubicWeights wx(cx.t), wy(cy.t);
  double z = 0.0;
  for (int j = 0; j < 4; ++j) {
    const double* row = heights_.data() + Mirror(cy.cell - 1 + j, ny_) * nx_;
    double row_z = 0.0;
    for (int i = 0; i < 4; ++i) row_z += wx.w[i] * row[Mirror(cx.cell - 1 + i, nx_)];
    z += wy.w[j] * row_z;
  }
  return z;
}

void HeightFieldTerrain::Evaluate(double x, double y, TerrainPoint& out) const {
  const AxisCell cx(x, origin_.x(), spacing_, nx_), cy(y, origin_.y(), spacing_, ny_);
  const CubicWeights wx(cx.t), wy(cy.t);
  // Partial derivatives with respect to the local (t_x, t_y).
  double z = 0.0, zx = 0.0, zy = 0.0, zxx = 0.0, zxy = 0.0, zyy = 0.0;
  for (int j = 0; j < 4; ++j) {
    const double* row = heights_.data() + Mirror(cy.cell - 1 + j, ny_) * nx_;
    double f = 0.0, df = 0.0, ddf = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double h = row[Mirror(cx.cell - 1 + i, nx_)];
      f += wx.w[i] * h;
      df += wx.dw[i] * h;
      ddf += wx.ddw[i] * h;
    }
    z += wy.w[j] * f;
    zx += wy.w[j] * df;
    zy += wy.dw[j] * f;
    zxx += wy.w[j] * ddf;
    zxy += wy.dw[j] * df;
    zyy += wy.ddw[j] * f;
  }
  // Outside the grid the held value does not change along that axis.
  const double sx = cx.inside ? 1.0 / spacing_ : 0.0;
  const double sy = cy.inside ? 1.0 / spacing_ : 0.0;
  FillGeometry(z, sx * zx, sy * zy, sx * sx * zxx, sx * sy * zxy, sy * sy * zyy, out);
}

double Ditch::Constraint(double x, double y) const {
  return 0.5 * width - std::abs(a * x + b * y + c) / std::hypot(a, b);  // (11) ditch strip
}

Vec2 Ditch::ConstraintGradient(double x, double y) const {
  const double sign = a * x + b * y + c >= 0.0 ? 1.0 : -1.0;
  return -sign / std::hypot(a, b) * Vec2(a, b);  // d/dp of (11)
}

void Ditch::Validate() const {
  RequireFinite("Ditch", "a", a);
  RequireFinite("Ditch", "b", b);
  RequireFinite("Ditch", "c", c);
  Require(a != 0.0 || b != 0.0, "Ditch", "(a, b)", 0.0, "must not both be zero");
  Require(std::isfinite(width) && width > 0.0, "Ditch", "width", width,
          "must be positive and finite");
}

double ConvexRegion::SignedDistance(const Vec3& p) const {
  double distance = -std::numeric_limits<double>::infinity();
  for (const HalfSpace& face : faces) {
    distance = std::max(distance, (face.a.dot(p) + face.b) / face.a.norm());
  }
  return distance;
}

Vec3 ConvexRegion::SignedDistanceGradient(const Vec3& p) const {
  double distance = -std::numeric_limits<double>::infinity();
  Vec3 gradient = Vec3::Zero();
  for (const HalfSpace& face : faces) {
    const double inv_norm = 1.0 / face.a.norm();
    const double face_distance = (face.a.dot(p) + face.b) * inv_norm;
    if (face_distance > distance) {
      distance = face_distance;
      gradient = face.a * inv_norm;
    }
  }
  return gradient;
}

void ConvexRegion::Validate() const {
  Require(!faces.empty(), "ConvexRegion", "faces.size()", 0.0, "must be positive");
  for (std::size_t j = 0; j < faces.size(); ++j) {
    const std::string face = "faces[" + std::to_string(j) + "]";
    for (int k = 0; k < 3; ++k) {
      RequireFinite("ConvexRegion", face + ".a[" + std::to_string(k) + "]", faces[j].a[k]);
    }
    RequireFinite("ConvexRegion", face + ".b", faces[j].b);
    Require(faces[j].a.squaredNorm() > 0.0, "ConvexRegion", face + ".a", 0.0, "must not be zero");
  }
}

bool Terrain::InsideAnyDitch(double x, double y) const {
  return std::any_of(ditches.begin(), ditches.end(),
                     [&](const Ditch& ditch) { return ditch.Contains(x, y); });
}

bool Terrain::InsideAllowedRegion(const Vec3& p) const {
  return allowed_regions.empty() ||
         std::any_of(allowed_regions.begin(), allowed_regions.end(),
                     [&](const ConvexRegion& region) { return region.Contains(p); });
}

int Terrain::NearestRegion(const Vec3& p) const {
  int nearest = -1;
  double nearest_distance = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < allowed_regions.size(); ++j) {
    const double distance = allowed_regions[j].SignedDistance(p);
    if (nearest < 0 || distance < nearest_distance) {
      nearest = static_cast<int>(j);
      nearest_distance = distance;
    }
  }
  return nearest;
}

void Terrain::Validate() const {
  if (!height) throw std::invalid_argument("Terrain: height must not be null");
  auto prefixed = [](const std::string& name, std::size_t j, const auto& item) {
    try {
      item.Validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("Terrain: " + name + "[" + std::to_string(j) + "]: " + e.what());
    }
  };
  for (std::size_t j = 0; j < ditches.size(); ++j) prefixed("ditches", j, ditches[j]);
  for (std::size_t j = 0; j < allowed_regions.size(); ++j) {
    prefixed("allowed_regions", j, allowed_regions[j]);
  }
}

}  // namespace caravan
