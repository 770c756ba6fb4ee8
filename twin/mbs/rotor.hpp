#pragma once
// A balanced rotor spinning on a carrier body (a wheel on its knuckle, a flywheel, a
// motor's armature): its angle relative to the carrier is a coordinate of its own and no
// unit vector of the rotor turns with it (ModelBuilder::add_rotor).
//
// The rotor's kinetic energy, with omega_k the carrier's angular velocity, a the axis, Is
// and It its axial and transverse inertia about its cog:
//   T = 1/2 m |v_cog|^2 + 1/2 omega_k^T I_w omega_k + Is theta' (omega_k . a) + 1/2 Is theta'^2,
// I_w = It (E - a a^T) + Is a a^T. The first two terms are a rigid mass of the carrier (the
// rotor's inertia is the same in every spin position), the last is a constant mass on
// theta; what is left, the gyroscopic coupling T_c = Is theta' (omega_k . a), is this
// inertial force element. With k a carrier unit vector perpendicular to a and n = a x k,
// omega_k . a = n . k' (for any rotation of the orthonormal pair (a, k)), and Lagrange's
// equations give, over (a, k, theta),
//   Q_a     = Is theta' (k x k'),
//   Q_k     = -Is (theta'' n + theta' (a' x k) + 2 theta' (a x k')),
//   Q_theta = -Is (n . k'' + (a' x k) . k'),
// with the mass block -dQ/dqdd: Is n between k and theta. Its K and C tangents are left
// out: the largest, Is theta' |k'| dt^2/4 against the masses, shifts no solution and costs
// the modified Newton iteration nothing measurable.
#include <memory>

#include "twin/mbs/element.hpp"

namespace twin::mbs {

// dofs: a (3), k (3), theta (1).
std::unique_ptr<Force> make_rotor_coupling(double spin_inertia);

}  // namespace twin::mbs
