#pragma once
/// Single-rigid-body dynamics of the team (paper §III-A): the continuous model (2a)-(3b), the
/// Lie-group semi-implicit Euler step (4a)-(4d) and its analytic Jacobians.
#include <Eigen/Core>
#include <vector>

#include "caravan/model/team.hpp"

namespace caravan {

/// A 12 x 12 block over one body's tangent state [dp, dtheta, dpdot, dOmega] (kBodyTangentDim).
using Mat12 = Eigen::Matrix<double, kBodyTangentDim, kBodyTangentDim>;
/// A 12 x 30 block: one body's tangent state by one robot's inputs u^i (kRobotInputDim, RobotInput's order).
using Mat12x30 = Eigen::Matrix<double, kBodyTangentDim, kRobotInputDim>;

/// r_h^i(x^0, x^i): robot i's hand relative to its CoM, world frame (fixed to the payload).
Vec3 HandPosition(const TeamDescription& team, int robot, const BodyState& x0, const BodyState& xi);

/// Linear acceleration (world) and angular acceleration (body frame) of one body.
struct BodyAcceleration {
  Vec3 a = Vec3::Zero();     ///< pddot, world [m/s^2]
  Vec3 wdot = Vec3::Zero();  ///< Omega-dot, body frame [rad/s^2]
};

/// Continuous dynamics (2a), (2b) for every robot and (3a), (3b) for the payload.
/// `extra_force_W` / `extra_torque_W` (optional, size R+1) add external wrenches about each CoM
/// (used by the simulator for disturbances). `acc` must have size R+1.
/// Sizes: `x` R+1 bodies, `u` and `contacts` R robots; forces in N, torques in N m, world frame.
/// Sizes are not checked (a hot path): wrong sizes are undefined behaviour, as for DiscreteStep.
void ContinuousDynamics(const TeamDescription& team, const TeamState& x, const TeamInput& u,
                        const TeamContacts& contacts, std::vector<BodyAcceleration>& acc,
                        const std::vector<Vec3>* extra_force_W = nullptr,
                        const std::vector<Vec3>* extra_torque_W = nullptr);

/// One discrete step (4a)-(4d) of length dt [s]. `x_next` must have size R+1; it may not alias `x`.
/// Adds TeamDescription::external_force_W when it is set. Allocation-free.
void DiscreteStep(const TeamDescription& team, double dt, const TeamState& x, const TeamInput& u,
                  const TeamContacts& contacts, TeamState& x_next);

/// Jacobians of DiscreteStep in the tangent layout [dp, dtheta, dpdot, dOmega] of each body
/// (orientation perturbed on the right through Exp, output likewise). Block structure: the payload
/// depends on itself and on every robot's input; robot i on itself, the payload and its own input.
struct StepJacobians {
  Mat12 dx0_dx0;                  ///< d x^0_{k+1} / d x^0_k
  std::vector<Mat12x30> dx0_dui;  ///< [i-1]: d x^0_{k+1} / d u^i_k
  std::vector<Mat12> dxi_dxi;     ///< [i-1]: d x^i_{k+1} / d x^i_k
  std::vector<Mat12> dxi_dx0;     ///< [i-1]: d x^i_{k+1} / d x^0_k
  std::vector<Mat12x30> dxi_dui;  ///< [i-1]: d x^i_{k+1} / d u^i_k

  /// Sizes the per-robot vectors to `num_robots` (allocates; call once at setup).
  void Resize(int num_robots);
};

/// Computes x_next (as DiscreteStep) and its Jacobians. `jac` must be Resize()d to R.
void DiscreteStepWithJacobians(const TeamDescription& team, double dt, const TeamState& x, const TeamInput& u,
                               const TeamContacts& contacts, TeamState& x_next, StepJacobians& jac);

}  // namespace caravan
