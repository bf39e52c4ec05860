// Rotations: Euler angles of any axis order, quaternions, matrices and the 6D representation.
//
// Conventions (README.md, "Conventions"): quaternions are (w, x, y, z) with the Hamilton product, matrices
// act on column vectors, and Euler angles are in degrees in the order a BVH file lists its
// rotation channels: channels "Zrotation Xrotation Yrotation" with values (a, b, c) give
// R = Rz(a) · Rx(b) · Ry(c).
#pragma once
#include <array>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace silk {

using glm::dmat3;
using glm::dquat;
using glm::dvec3;

enum class Axis { X = 0, Y = 1, Z = 2 };

/// Three distinct axes in file order.
using EulerOrder = std::array<Axis, 3>;

/// Quaternion of the rotation by `degrees` about one coordinate axis.
dquat axis_quat(Axis axis, double degrees);

/// R = R_order[0](angles[0]) · R_order[1](angles[1]) · R_order[2](angles[2]), angles in degrees.
dquat euler_to_quat(const dvec3& angles_degrees, const EulerOrder& order);
dmat3 euler_to_mat(const dvec3& angles_degrees, const EulerOrder& order);

/// Inverse of euler_to_quat: angles in degrees, in `order`, with the middle angle in
/// [-90, 90] and the others in (-180, 180]. At gimbal lock the last angle is 0.
dvec3 quat_to_euler(const dquat& q, const EulerOrder& order);
dvec3 mat_to_euler(const dmat3& m, const EulerOrder& order);

dmat3 quat_to_mat(const dquat& q);
/// Unit quaternion of a rotation matrix (sign: w >= 0).
dquat mat_to_quat(const dmat3& m);

/// The 6D representation (Zhou et al. 2019): the first two columns of the matrix,
/// flattened row by row as TST does: (m00, m01, m10, m11, m20, m21).
std::array<double, 6> mat_to_6d(const dmat3& m);
/// Gram-Schmidt back to a rotation matrix: normalise column 1, orthogonalise column 2 against
/// it and normalise, column 3 = column 1 × column 2. A degenerate input gives the identity.
dmat3 mat_from_6d(const double* six);

/// A direction for people: "+X" ... "-Z" for a unit coordinate axis, else "(x, y, z)" with
/// three decimals.
std::string axis_name(const dvec3& v);

/// Rotation about +Y by `radians`: R_y(θ) e_x = (cos θ, 0, −sin θ). The second form takes the
/// angle's cosine and sine.
dmat3 yaw_mat(double radians);
dmat3 yaw_mat(double cos_yaw, double sin_yaw);
dquat yaw_quat(double radians);

/// The angle of the turn from a to b, in radians within [0, π]: 2 atan2(|v|, |w|) of a⁻¹ b, a
/// quaternion and its negation being one rotation (exact near zero, where 2 acos |w| loses
/// half the digits; tolerant of a small drift in norm).
double turn_angle(const dquat& a, const dquat& b);

/// The shortest-arc rotation taking direction v to direction w (any lengths; identity when
/// either is zero, half a turn about some perpendicular when they are opposite).
dquat shortest_arc(const dvec3& v, const dvec3& w);

/// The official LaFAN1 SLERP: both ends normalised, shorter arc (the end is negated when
/// the dot product is negative), LERP when 1 − dot < 0.01, result renormalised.
dquat slerp_shorter_arc(const dquat& a, const dquat& b, double t);

/// The uniform Catmull-Rom spline through rotations a, b, c, d (evenly spaced in time), between
/// b (t = 0) and c (t = 1): the spline of the quaternions (signs chained) in R⁴, normalised. It
/// passes through b and c, and its rate of turn at each is the same from either side, so
/// consecutive segments join without the kink slerp leaves at every knot. Over even steps about
/// one axis it turns at constant speed within a small fraction of a step.
dquat catmull_rom(const dquat& a, const dquat& b, const dquat& c, const dquat& d, double t);
/// The same spline through four points.
dvec3 catmull_rom(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& d, double t);

/// The sign chain of LaFAN1's remove_quat_discontinuities: walking forward from `reference`
/// (the previous, already fixed quaternion), negate each quaternion whose dot product with
/// its predecessor is negative. `stride` steps through interleaved storage.
void make_continuous(dquat* q, int count, int stride, dquat reference);
void make_continuous(dquat* q, int count, int stride);  // reference: q[0] itself

}  // namespace silk
