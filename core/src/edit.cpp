// Editing a clip (edit.hpp): poses, turning a joint, rigid moves, reaching, joining takes.
#include "silk/edit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "common.hpp"
#include "silk/ik.hpp"
#include "silk/kinematics.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

bool has(const Joint& joint, Channel::Kind kind) {
  return std::any_of(joint.channels.begin(), joint.channels.end(), [&](const Channel& c) { return c.kind == kind; });
}

bool finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void require_frames(const Clip& clip, int first, int last, const char* what) {
  require(first >= 0 && first <= last && last < clip.frames(),
          std::string(what) + ": frames " + std::to_string(first) + " to " + std::to_string(last) + " are not within the clip's " +
              std::to_string(clip.frames()) + " frames");
}

dvec3 on_ground(const dvec3& p, const dvec3& up) { return p - glm::dot(p, up) * up; }

// Where the character faces in a global pose: the hips' forward axis laid on the ground.
dvec3 heading(const Poses& global, int frame, const BodyMapping& m) {
  const dvec3 f = on_ground(global.rotation(frame, m.hips) * m.forward, m.up);
  require(glm::length(f) > 1e-9, "join: the hips face straight up or down in the frame the clips meet at");
  return glm::normalize(f);
}

bool same_skeleton(const Skeleton& a, const Skeleton& b) { return a.names() == b.names() && a.parents() == b.parents(); }

}  // namespace

void set_pose(Clip& clip, int frame, const std::vector<dquat>& rotations, const std::vector<dvec3>& positions) {
  require_frames(clip, frame, frame, "set pose");
  const int J = clip.skeleton.size();
  require(rotations.size() == std::size_t(J) && positions.size() == std::size_t(J),
          "set pose: expected one rotation and one position for each of the " + std::to_string(J) + " joints, got " +
              std::to_string(rotations.size()) + " and " + std::to_string(positions.size()));
  for (int j = 0; j < J; ++j) {
    const Joint& joint = clip.skeleton.joints[j];
    const dquat& q = rotations[j];
    const double length = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    require(std::isfinite(length) && std::abs(length - 1.0) <= kUnitTolerance,
            "set pose: the rotation of '" + joint.name + "' has length " + std::to_string(length) +
                ", more than " + std::to_string(kUnitTolerance) + " from a unit quaternion");
    require(finite(positions[j]), "set pose: the position of '" + joint.name + "' is not finite");
    // Its BVH line could not hold the turn that forward kinematics would show.
    require(has(joint, Channel::Kind::Rotation) || turn_angle(q, clip.local.rotation(frame, j)) <= 1e-9,
            "set pose: '" + joint.name + "' has no rotation channels, so it cannot turn");
    require(has(joint, Channel::Kind::Position) || glm::length(positions[j] - joint.offset) <= 1e-9 * (1.0 + glm::length(joint.offset)),
            "set pose: '" + joint.name + "' has no position channels, so its position is its offset");
  }
  for (int j = 0; j < J; ++j) {
    clip.local.rotation(frame, j) = rotations[j] / std::sqrt(glm::dot(rotations[j], rotations[j]));
    clip.local.position(frame, j) = positions[j];
  }
}

void turn_joint(Clip& clip, int frame, int joint, const dquat& turn) {
  require_frames(clip, frame, frame, "turn joint");
  const Skeleton& s = clip.skeleton;
  require(joint >= 0 && joint < s.size(), "turn joint: the clip has no joint " + std::to_string(joint) + ": its " +
                                              std::to_string(s.size()) + " joints are 0 to " + std::to_string(s.size() - 1));
  const Joint& j = s.joints[joint];
  const double length = std::sqrt(glm::dot(turn, turn));
  require(std::isfinite(length) && std::abs(length - 1.0) <= kUnitTolerance,
          "turn joint: the turn of '" + j.name + "' has length " + std::to_string(length) + ", more than " +
              std::to_string(kUnitTolerance) + " from a unit quaternion");
  const dquat d = turn / length;
  if (!has(j, Channel::Kind::Rotation)) {
    require(turn_angle(d, dquat(1, 0, 0, 0)) <= 1e-9, "turn joint: '" + j.name + "' has no rotation channels, so it cannot turn");
    return;  // no turn: nothing for its BVH line to hold
  }
  // G = P · L becomes d · G, so L becomes P⁻¹ · d · P · L; P, the parent's global rotation,
  // multiplied from the root down as forward kinematics does.
  std::vector<int> chain;
  for (int k = j.parent; k >= 0; k = s.joints[k].parent) chain.push_back(k);
  dquat parent(1, 0, 0, 0);
  for (auto k = chain.rbegin(); k != chain.rend(); ++k) parent = parent * clip.local.rotation(frame, *k);
  dquat& local = clip.local.rotation(frame, joint);
  local = glm::normalize(glm::inverse(parent) * d * parent * local);
}

void move_frames(Clip& clip, int first, int last, const dvec3& up_axis, const dvec3& pivot, double yaw, const dvec3& shift) {
  require_frames(clip, first, last, "move frames");
  require(glm::length(up_axis) > 1e-9 && finite(up_axis) && finite(pivot) && finite(shift) && std::isfinite(yaw),
          "move frames: the up axis, pivot, turn and shift must be finite (and up not zero)");
  const dvec3 up = glm::normalize(up_axis);
  const dvec3 move = on_ground(shift, up);
  const dquat turn = glm::angleAxis(yaw, up);
  for (int r = 0; r < clip.skeleton.size(); ++r) {
    const Joint& root = clip.skeleton.joints[r];
    if (root.parent >= 0) continue;
    require(has(root, Channel::Kind::Position) || glm::length(move) == 0.0,
            "move frames: the root '" + root.name + "' has no position channels to move");
    require(has(root, Channel::Kind::Rotation) || yaw == 0.0, "move frames: the root '" + root.name + "' has no rotation channels to turn");
    for (int f = first; f <= last; ++f) {
      dquat& q = clip.local.rotation(f, r);
      dvec3& p = clip.local.position(f, r);
      q = glm::normalize(turn * q);
      if (has(root, Channel::Kind::Position)) p = pivot + turn * (p - pivot) + move;
    }
  }
}

std::string to_string(LimbEnd end) {
  switch (end) {
    case LimbEnd::LeftHand: return "left hand";
    case LimbEnd::RightHand: return "right hand";
    case LimbEnd::LeftFoot: return "left foot";
    case LimbEnd::RightFoot: return "right foot";
  }
  return "?";
}

LimbEnd parse_limb_end(const std::string& text) {
  for (LimbEnd e : {LimbEnd::LeftHand, LimbEnd::RightHand, LimbEnd::LeftFoot, LimbEnd::RightFoot})
    if (to_string(e) == text) return e;
  throw Error("unknown limb '" + text + "': expected left hand, right hand, left foot or right foot");
}

void reach(Clip& clip, const BodyMapping& mapping, int frame, LimbEnd end, const dvec3& target) {
  require_frames(clip, frame, frame, "reach");
  require(finite(target), "reach: the target is not finite");
  const LimbJoints& side = mapping.side(end == LimbEnd::LeftHand || end == LimbEnd::LeftFoot ? 0 : 1);
  const bool arm = end == LimbEnd::LeftHand || end == LimbEnd::RightHand;
  const Limb limb = arm ? Limb{side.upper_arm, side.forearm, side.hand} : Limb{side.thigh, side.shin, side.foot};
  const Skeleton& s = clip.skeleton;
  require(limb.upper >= 0 && limb.middle >= 0 && limb.end >= 0, "reach: the mapping has no " + to_string(end));
  const auto name = [&](int j) { return "'" + s.joints[j].name + "'"; };
  require(s.joints[limb.middle].parent == limb.upper && s.joints[limb.end].parent == limb.middle,
          "reach: the " + to_string(end) + "'s limb " + name(limb.upper) + " → " + name(limb.middle) + " → " + name(limb.end) +
              " has joints between its parts, and two-bone IK needs a chain of two bones");
  // The limb's usual bend plane, from the clip's own motion, keeps a near-straight limb from
  // bending to a side it never bends to.
  const dvec3 hinge = limb_hinge(clip.local, limb);
  solve_limb(clip.local, s, frame, limb, target, hinge);
}

Clip resample(const Clip& clip, double frame_time) {
  for (double t : {clip.frame_time, frame_time})
    require(usable_frame_time(t), [&] { return "resample: " + unusable_frame_time(t); });
  require(clip.frames() >= 1, "resample: the clip has no frames");
  const double duration = (clip.frames() - 1) * clip.frame_time;
  // A rate far above the clip's would make more frames than memory holds: at most a million
  // (over 9 hours at 30 fps).
  const double count = 1.0 + std::floor(duration / frame_time + 1e-9);
  require(count <= 1e6, [&] {
    char text[160];
    std::snprintf(text, sizeof text, "resample: %.0f frames of %g s would be more than a million", count, frame_time);
    return std::string(text);
  });
  const int frames = static_cast<int>(count);
  const int J = clip.skeleton.size();
  Clip out;
  out.skeleton = clip.skeleton;
  out.frame_time = frame_time;
  out.local = Poses(frames, J);
  for (int f = 0; f < frames; ++f) {
    const double at = std::min(f * frame_time / clip.frame_time, double(clip.frames() - 1));
    const int k = std::min(static_cast<int>(std::floor(at)), clip.frames() - 1);
    const int next = std::min(k + 1, clip.frames() - 1);
    const double w = at - k;
    for (int j = 0; j < J; ++j) {
      out.local.rotation(f, j) = slerp_shorter_arc(clip.local.rotation(k, j), clip.local.rotation(next, j), w);
      out.local.position(f, j) = clip.local.position(k, j) + w * (clip.local.position(next, j) - clip.local.position(k, j));
    }
  }
  return out;
}

JoinedClips join_clips(const Clip& a, const BodyMapping& a_mapping, const Clip& b_clip, const BodyMapping& b_mapping,
                       int transition, std::shared_ptr<const ModelRig> rig) {
  require(transition >= 1, "join: the transition must be at least one frame, got " + std::to_string(transition));
  require(a.frames() >= 1 && b_clip.frames() >= 1, "join: both clips need frames");
  // Frame times printed to different digits (1/30 as 0.0333333 and 0.033333) are one rate.
  const bool same_rate = std::abs(b_clip.frame_time - a.frame_time) <= 1e-4 * a.frame_time;
  Clip b = same_rate ? b_clip : resample(b_clip, a.frame_time);
  if (!same_skeleton(a.skeleton, b.skeleton)) {
    require(rig != nullptr, "join: the second clip's skeleton is not the first's, and joining other rigs needs the model's to retarget through");
    // Through the model's skeleton: b onto it, then onto a's, starting from a's last pose for
    // what a's mapping does not cover.
    const Retarget to(b, b_mapping, rig), from(a, a_mapping, rig);
    const int J = a.skeleton.size(), B = b.skeleton.size(), M = rig->skeleton.size();
    Clip onto;
    onto.skeleton = a.skeleton;
    onto.frame_time = a.frame_time;
    onto.local = Poses(b.frames(), J);
    std::vector<dquat> mr(static_cast<std::size_t>(M));
    std::vector<dvec3> mp(static_cast<std::size_t>(M));
    for (int f = 0; f < b.frames(); ++f) {
      to.to_model(&b.local.rotations[at(f, B)], &b.local.positions[at(f, B)], mr.data(), mp.data());
      for (int j = 0; j < J; ++j) {
        onto.local.rotation(f, j) = a.local.rotation(a.frames() - 1, j);
        onto.local.position(f, j) = a.local.position(a.frames() - 1, j);
      }
      from.from_model(mr.data(), mp.data(), &onto.local.rotations[at(f, J)], &onto.local.positions[at(f, J)]);
    }
    b = std::move(onto);
  }
  const BodyMapping& bm = same_skeleton(a.skeleton, b_clip.skeleton) ? b_mapping : a_mapping;
  const dvec3 up = glm::normalize(a_mapping.up);

  // Where b starts: a's last hips ground position advanced by their mean speed over a's last
  // (up to) five frames for the transition and one frame more, facing as a ends.
  const Poses ga = forward_kinematics(a.skeleton, a.local.slice(std::max(0, a.frames() - 6), std::min(a.frames(), 6)));
  const int last = ga.frames - 1;
  const dvec3 velocity = last > 0 ? on_ground(ga.position(last, a_mapping.hips) - ga.position(0, a_mapping.hips), up) / double(last) : dvec3(0.0);
  const dvec3 start = on_ground(ga.position(last, a_mapping.hips), up) + velocity * double(transition + 1);
  const Poses gb = forward_kinematics(b.skeleton, b.local.slice(0, 1));
  const dvec3 fa = heading(ga, last, a_mapping), fb = heading(gb, 0, bm);
  const double yaw = std::atan2(glm::dot(glm::cross(fb, fa), up), glm::dot(fb, fa));
  const dvec3 pivot = on_ground(gb.position(0, bm.hips), up);
  move_frames(b, 0, b.frames() - 1, up, pivot, yaw, start - pivot);

  JoinedClips out;
  out.transition_start = a.frames();
  out.transition_frames = transition;
  out.clip.skeleton = a.skeleton;
  out.clip.frame_time = a.frame_time;
  const int J = a.skeleton.size(), F = a.frames() + transition + b.frames();
  out.clip.local = Poses(F, J);
  for (int f = 0; f < F; ++f) {
    const bool in_a = f < a.frames(), in_b = f >= a.frames() + transition;
    for (int j = 0; j < J; ++j) {
      if (in_a || in_b) {
        const Poses& from = in_a ? a.local : b.local;
        const int k = in_a ? f : f - a.frames() - transition;
        out.clip.local.rotation(f, j) = from.rotation(k, j);
        out.clip.local.position(f, j) = from.position(k, j);
      } else {  // the interpolation until the transition is in-betweened
        const double w = double(f - a.frames() + 1) / double(transition + 1);
        out.clip.local.rotation(f, j) = slerp_shorter_arc(a.local.rotation(a.frames() - 1, j), b.local.rotation(0, j), w);
        out.clip.local.position(f, j) = glm::mix(a.local.position(a.frames() - 1, j), b.local.position(0, j), w);
      }
    }
    if (in_a || in_b) out.keys.push_back(f);
  }
  return out;
}

}  // namespace silk
