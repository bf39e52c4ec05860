// Retargeting through anatomical frames (retarget.hpp; docs/retargeting.md).
#include "silk/retarget.hpp"

#include <algorithm>
#include <cmath>

#include "silk/error.hpp"
#include "silk/profile.hpp"
#include "silk/kinematics.hpp"
#include "silk/model_file.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

constexpr double kTiny = 1e-12;

// Two frames of one part that agree within this come from rigs of one build: the finer of
// the two fits is kept (on Bandai Namco's own clips, walks and runs alike, they agree within
// 2 degrees).
constexpr double kSameRig = 10.0 * 3.14159265358979 / 180.0;
// How far a clavicle's median elevation moves with the motion on one rig: a Bandai Namco run
// carries the left one 11-14 degrees above a walk, and above the model's training mean.
constexpr double kClavicleMotion = 15.0 * 3.14159265358979 / 180.0;
// A joint that turns less than this in a whole clip is one the rig holds still.
constexpr double kStill = 1e-3 * 3.14159265358979 / 180.0;

// The parts whose frames and swings the retargeting uses, on one skeleton. `primary` runs
// from joint `from` to joint `to`; the secondary is the body's forward, or its left (`lateral`).
struct Role {
  int joint = -1;
  int from = -1, to = -1;
  bool lateral = false;
  int next = -1;  // the part the bone points to (the swing), -1 for none
  int from2 = -1, to2 = -1;  // when set: the secondary runs from2 → to2 instead
  int rigid_from = -1, rigid_to = -1;  // a rigid child's bone, the secondary when rigs agree
  // A bone whose elevation the rig's build decides (where a clavicle ends, how high the ankle
  // sits above the toe): how it is calibrated (Build below).
  enum class Build { None, Clavicle, Foot } build = Build::None;
  // When set: the secondary is the hinge of the chain hinge[0] → hinge[1] → hinge[2] (the
  // normal of its bend, weighted by how far it bends), fixed in the bones of an elbow.
  int hinge[3] = {-1, -1, -1};
  // Added to `to`, in its axes: a foot without a toe joint points to its End Site.
  dvec3 tip{0.0};
};

// Where a role's primary ends in frame f: joint `to`, or the point `tip` past it.
dvec3 primary_end(const Role& role, const Poses& g, int f) { return g.position(f, role.to) + g.rotation(f, role.to) * role.tip; }

struct Roles {
  std::vector<Role> spine;  // hips first, then the spine chain
  Role neck, head;
  Role limb[2][8];  // clavicle, upper arm, forearm, hand, thigh, shin, foot, toe
};

// The legs' length from the skeleton's offsets (thigh to shin to foot, through any joints
// between), for scale-free thresholds.
double leg_rest(const Skeleton& s, const BodyMapping& m) {
  double sum = 0.0;
  for (int j = m.left.foot; j >= 0 && j != m.left.thigh; j = s.joints[j].parent) sum += glm::length(s.joints[j].offset);
  return sum;
}

// The roles of mapping m's parts on its skeleton sk (whose offsets say which joints have a bone).
Roles roles_of(const BodyMapping& m, const Skeleton& sk) {
  Roles r;
  const int neck = m.neck, head = m.head, chest = m.chest();
  const double bone = 1e-3 * leg_rest(sk, m);  // an offset no longer is no bone
  // The hips' rigid child: the first spine joint with a bone (CMU's LowerBack sits on the hips,
  // and the direction to it is none: the torso's average stood in for it).
  int rigid = chest;
  for (auto j = m.spine.rbegin(); j != m.spine.rend(); ++j)
    if (glm::length(sk.joints[*j].offset) > bone) rigid = *j;
  // The hips and the chest carry rigid pairs of children (the thighs, the clavicles): their
  // frames take the line between them as the primary, so those children land exactly, and
  // the direction of the torso above them (to the neck, to the head) as the secondary: how
  // the torso rises from the pelvis is the body's, not the rig's (a rig's first spine joint
  // may sit straight above the hips or behind them).
  r.spine.push_back({m.hips, m.right.thigh, m.left.thigh, false, -1, m.hips, neck, m.hips, rigid});
  for (std::size_t i = 0; i < m.spine.size(); ++i) {
    const int j = m.spine[i];
    const bool is_chest = i + 1 == m.spine.size();
    if (is_chest) {
      const bool clavicles = m.left.clavicle >= 0 && m.right.clavicle >= 0;
      r.spine.push_back({j, clavicles ? m.right.clavicle : m.right.upper_arm, clavicles ? m.left.clavicle : m.left.upper_arm,
                         false, -1, j, head, j, neck});
    } else {
      r.spine.push_back({j, j, neck, false, m.spine[i + 1]});
    }
  }
  const bool one = neck == head;
  r.neck = {neck, one ? chest : neck, one ? neck : head, false, one ? -1 : head};
  r.head = {head, one ? chest : neck, head, false, -1};
  if (one) r.neck.from = chest, r.neck.to = neck;
  for (int s = 0; s < 2; ++s) {
    const LimbJoints& l = m.side(s);
    Role* L = r.limb[s];
    L[0] = {l.clavicle, l.clavicle, l.upper_arm, false, l.upper_arm};
    L[0].build = Role::Build::Clavicle;
    L[1] = {l.upper_arm, l.upper_arm, l.forearm, false, l.forearm};
    L[2] = {l.forearm, l.forearm, l.hand, false, l.hand};
    L[3] = {l.hand, l.forearm, l.hand, false, -1};
    for (int k = 1; k <= 3; ++k) L[k].hinge[0] = l.upper_arm, L[k].hinge[1] = l.forearm, L[k].hinge[2] = l.hand;
    L[4] = {l.thigh, l.thigh, l.shin, false, l.shin};
    L[5] = {l.shin, l.shin, l.foot, false, l.foot};
    // A foot points to its toe or, without one (Perception Neuron's), to its End Site, the
    // toes' place; with neither, its shin frames it.
    const Joint& foot = sk.joints[l.foot];
    if (l.toe >= 0) {
      L[6] = Role{l.foot, l.foot, l.toe, true, l.toe};
      L[6].build = Role::Build::Foot;
    } else if (foot.has_end_site && glm::length(foot.end_site) > bone) {
      L[6] = Role{l.foot, l.foot, l.foot, true, -1};
      L[6].tip = foot.end_site;
      L[6].build = Role::Build::Foot;
    } else {
      L[6] = Role{l.foot, l.shin, l.foot, true, -1};
    }
    L[7] = {l.toe, l.foot, l.toe, true, -1};
    if (l.clavicle < 0) L[0] = Role{};
    if (l.toe < 0) L[7] = Role{};
  }
  return r;
}

// The anatomical frame of one role in its joint's local axes, averaged over the poses.
dmat3 anatomical_frame(const Role& role, const BodyMapping& m, const Poses& g) {
  dvec3 p(0.0), s(0.0);
  for (int f = 0; f < g.frames; ++f) {
    const dquat inv = glm::conjugate(g.rotation(f, role.joint));
    p += inv * (primary_end(role, g, f) - g.position(f, role.from));
    dvec3 lat = g.position(f, m.left.thigh) - g.position(f, m.right.thigh);
    lat -= glm::dot(lat, m.up) * m.up;
    if (!(glm::length(lat) > kTiny)) continue;
    lat = glm::normalize(lat);
    if (role.hinge[0] >= 0) {
      const dvec3 a = g.position(f, role.hinge[0]), b = g.position(f, role.hinge[1]), c = g.position(f, role.hinge[2]);
      const double l1 = glm::length(b - a), l2 = glm::length(c - b);
      if (l1 > kTiny && l2 > kTiny) s += inv * (glm::cross(b - a, c - b) / (l1 * l2));
    } else if (role.from2 >= 0) {
      s += inv * (g.position(f, role.to2) - g.position(f, role.from2));
    } else {
      s += inv * (role.lateral ? lat : glm::cross(lat, m.up));  // forward = left × up
    }
  }
  if (!(glm::length(p) > kTiny)) p = dvec3(1, 0, 0);
  p = glm::normalize(p);
  s -= glm::dot(s, p) * p;
  if (!(glm::length(s) > kTiny)) s = glm::cross(p, std::abs(p.x) < 0.6 ? dvec3(1, 0, 0) : dvec3(0, 1, 0));
  s = glm::normalize(s);
  return dmat3(p, s, glm::cross(p, s));
}

// A bone's elevation above the horizontal, asin(bone · up), in radians, at a joint's typical
// pose: the median over the poses (Y up) for a clavicle; for a foot, over the fifth of them
// with the lowest ankle, where the foot stands flat on any rig.
double build_elevation(const Role& role, const Poses& g) {
  std::vector<int> frames(static_cast<std::size_t>(g.frames));
  for (int f = 0; f < g.frames; ++f) frames[static_cast<std::size_t>(f)] = f;
  if (role.build == Role::Build::Foot) {
    std::sort(frames.begin(), frames.end(),
              [&](int x, int y) { return g.position(x, role.joint).y < g.position(y, role.joint).y; });
    frames.resize(std::max<std::size_t>(1, frames.size() / 5));
  }
  std::vector<double> e;
  for (int f : frames) {
    const dvec3 bone = primary_end(role, g, f) - g.position(f, role.from);
    if (glm::length(bone) > kTiny) e.push_back(std::asin(std::clamp(glm::normalize(bone).y, -1.0, 1.0)));
  }
  if (e.empty()) return 0.0;
  std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

// The joint's local axis that raises its bone (bone × up, as the joint sees it), averaged.
dvec3 raising_axis(const Role& role, const Poses& g) {
  dvec3 k(0.0);
  for (int f = 0; f < g.frames; ++f)
    k += glm::conjugate(g.rotation(f, role.joint)) *
         glm::cross(primary_end(role, g, f) - g.position(f, role.from), dvec3(0.0, 1.0, 0.0));
  return glm::length(k) > kTiny ? glm::normalize(k) : dvec3(0.0);
}

// One frame's globals from locals (rotations, positions per joint).
void frame_fk(const Skeleton& sk, const dquat* r, const dvec3* p, std::vector<dquat>& gr, std::vector<dvec3>& gp) {
  const int J = sk.size();
  gr.resize(static_cast<std::size_t>(J));
  gp.resize(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) {
    const int parent = sk.joints[j].parent;
    if (parent < 0) {
      gr[j] = r[j], gp[j] = p[j];
    } else {
      gr[j] = gr[parent] * r[j];
      gp[j] = gp[parent] + gr[parent] * p[j];
    }
  }
}

// The vector from joint `from` to its descendant `to`, in `from`'s local axes, through the
// locals of the joints between them.
dvec3 chain_vector(const Skeleton& sk, int from, int to, const dquat* r, const dvec3* p) {
  dvec3 v = p[to];
  for (int k = sk.joints[to].parent; k != from && k >= 0; k = sk.joints[k].parent) v = p[k] + r[k] * v;
  return v;
}

// Leg length: thigh to shin to foot, left and right averaged, in one pose.
double leg_length(const BodyMapping& m, const Poses& g, int f) {
  double sum = 0.0;
  for (int s = 0; s < 2; ++s) {
    const LimbJoints& l = m.side(s);
    sum += glm::length(g.position(f, l.shin) - g.position(f, l.thigh)) + glm::length(g.position(f, l.foot) - g.position(f, l.shin));
  }
  return sum / 2.0;
}


bool moves(const Joint& j) {
  for (const Channel& c : j.channels)
    if (c.kind == Channel::Kind::Position) return true;
  return false;
}

}  // namespace

ModelRig model_rig(const SilkModel& model) {
  ModelRig rig;
  const int J = static_cast<int>(model.joints.size());
  for (int j = 0; j < J; ++j) {
    Joint joint;
    joint.name = model.joints[j];
    joint.parent = model.parents[j];
    joint.offset = model.offsets[j];
    if (j == model.hip || joint.parent < 0)
      for (Axis a : {Axis::X, Axis::Y, Axis::Z}) joint.channels.push_back({Channel::Kind::Position, a});
    for (Axis a : {Axis::Z, Axis::Y, Axis::X}) joint.channels.push_back({Channel::Kind::Rotation, a});
    rig.skeleton.joints.push_back(joint);
  }
  // Its reference poses (or, in older files, the mean pose of its statistics): static
  // feature rows, root-space positions and 6D rotations per joint.
  const std::vector<std::vector<double>> mean_only = {model.stats.output_mean};
  const std::vector<std::vector<double>>& rows = model.reference_poses.empty() ? mean_only : model.reference_poses;
  rig.poses = Poses(static_cast<int>(rows.size()), J);
  for (int f = 0; f < rig.poses.frames; ++f) {
    const std::vector<double>& row = rows[static_cast<std::size_t>(f)];
    if (row.size() != static_cast<std::size_t>(9 * J + 4)) throw Error(model.source + ": its statistics do not fit its skeleton");
    for (int j = 0; j < J; ++j) {
      const double* p = row.data() + 4 + 3 * j;
      rig.poses.position(f, j) = dvec3(p[0], p[1], p[2]);
      rig.poses.rotation(f, j) = mat_to_quat(mat_from_6d(row.data() + 4 + 3 * J + 6 * j));
    }
  }
  rig.ankle_ground = builtin_ankle_height(model.profile_name);
  try {
    rig.mapping = map_skeleton(rig.skeleton, rig.poses);
  } catch (const Error& e) {
    throw Error(model.source + ": its skeleton is not one the retargeting can map (" + e.what() + ")");
  }
  return rig;
}

Retarget::Retarget(const Clip& clip, const BodyMapping& mapping, std::shared_ptr<const ModelRig> model_rig)
    : clip_skeleton_(clip.skeleton), model_(std::move(model_rig)), mapping_(mapping) {
  const ModelRig& model = *model_;
  const Skeleton& cs = clip.skeleton;
  const Skeleton& ms = model.skeleton;
  up_ = shortest_arc(mapping.up, dvec3(0, 1, 0));
  Poses g = sampled_global(clip, 256);
  for (dquat& q : g.rotations) q = up_ * q;
  for (dvec3& p : g.positions) p = up_ * p;
  BodyMapping up_mapping = mapping;
  up_mapping.up = dvec3(0, 1, 0);

  double clip_leg = 0.0;
  for (int f = 0; f < g.frames; ++f) clip_leg += leg_length(mapping, g, f);
  clip_leg /= double(std::max(1, g.frames));
  // The model's bones are its offsets (a mean pose averages positions, which shortens a
  // bending leg); the clip's are measured in its poses (position channels may carry them).
  const Poses model_rest = forward_kinematics(ms, [&] {
    Poses rest(1, ms.size());
    for (int j = 0; j < ms.size(); ++j) rest.position(0, j) = ms.joints[j].offset;
    return rest;
  }());
  const double model_leg = leg_length(model.mapping, model_rest, 0);
  if (!(clip_leg > kTiny) || !std::isfinite(clip_leg))
    throw Error("cannot retarget: the clip's legs ('" + cs.joints[mapping.left.thigh].name + "', '" +
                cs.joints[mapping.right.thigh].name + "') have no length");
  scale_ = model_leg / clip_leg;

  // Pair the roles of both skeletons; the spine chains pair first with first, chest with chest.
  Roles mr = roles_of(model.mapping, ms);
  const Roles cr = roles_of(up_mapping, cs);
  std::vector<std::pair<Role, Role>> pairs;
  // A spine joint that sits on the one before it (CMU's zero-length lowerback on the hips)
  // bends nothing the model's spine joints see: it is left to the interpolation.
  std::vector<Role> clip_spine = {cr.spine.front()};
  for (std::size_t k = 1; k < cr.spine.size(); ++k)
    if (k + 1 == cr.spine.size() || glm::length(cs.joints[cr.spine[k].joint].offset) > 1e-3 * leg_rest(cs, mapping))
      clip_spine.push_back(cr.spine[k]);
  // Hips with hips, chest with chest, the joints between spread evenly; a model joint left
  // over (the clip's spine is shorter) keeps its mean local rotation.
  const std::size_t mn = mr.spine.size(), cn = clip_spine.size();
  for (std::size_t i = 0; i < mn; ++i) {
    std::size_t k;
    if (i == 0) k = 0;
    else if (i + 1 == mn) k = cn - 1;
    else if (cn >= mn) k = 1 + ((i - 1) * (cn - 2) + (mn - 2) / 2) / (mn - 2);
    else if (i + 1 < cn) k = i;
    else continue;
    pairs.push_back({mr.spine[i], clip_spine[k]});
  }
  pairs.push_back({mr.neck, cr.neck});
  pairs.push_back({mr.head, cr.head});
  for (int s = 0; s < 2; ++s) {
    // A clip's foot framed by its shin is matched with the model's framed the same way: the
    // model's toe direction against the clip's shin put its feet a quarter turn down.
    if (const Role& foot = cr.limb[s][6]; foot.joint >= 0 && foot.from != foot.joint) {
      const LimbJoints& ml = model.mapping.side(s);
      mr.limb[s][6] = Role{ml.foot, ml.shin, ml.foot, true, -1};
    }
    for (int k = 0; k < 8; ++k)
      if (mr.limb[s][k].joint >= 0 && cr.limb[s][k].joint >= 0) pairs.push_back({mr.limb[s][k], cr.limb[s][k]});
  }

  link_of_clip_.assign(cs.joints.size(), -1);
  link_of_model_.assign(ms.joints.size(), -1);
  for (const auto& [m, c] : pairs) {
    if (link_of_model_[m.joint] >= 0) continue;  // a neck that is also the head
    Link link;
    link.model = m.joint;
    link.clip = c.joint;
    const dmat3 am = anatomical_frame(m, model.mapping, model.poses), ac = anatomical_frame(c, up_mapping, g);
    link.offset = glm::normalize(mat_to_quat(ac * glm::transpose(am)));
    // The torso's direction averages over the clip's motion; a rigid child's bone (the first
    // spine joint, the neck) is exact, but means the same only on rigs of one build. Take the
    // child when both agree within kSameRig (on Bandai Namco's own clips, walks and runs
    // alike, they agree within 2 degrees; LaFAN1's first spine joint sits 20-36 off).
    if (m.rigid_from >= 0 && c.rigid_from >= 0 && glm::length(ms.joints[m.rigid_to].offset) > kTiny &&
        glm::length(cs.joints[c.rigid_to].offset) > kTiny) {
      Role mr2 = m, cr2 = c;
      mr2.from2 = m.rigid_from, mr2.to2 = m.rigid_to, cr2.from2 = c.rigid_from, cr2.to2 = c.rigid_to;
      const dquat rigid = glm::normalize(
          mat_to_quat(anatomical_frame(cr2, up_mapping, g) * glm::transpose(anatomical_frame(mr2, model.mapping, model.poses))));
      if (turn_angle(rigid, link.offset) < kSameRig) link.offset = rigid;
    }
    // A bone the build decides: a CMU clavicle rises 23-27 degrees where Bandai Namco's lies
    // within 7 of level, and a standing CMU foot points 12-28 degrees down where Bandai Namco's
    // points 40 (an ankle placed higher above the toe). Matched bone for bone, the model saw
    // shrugged shoulders and flat feet it never learnt; so the model's bone is raised by the
    // difference of the typical elevations, O_j' = O_j C, C a turn about the joint's raising
    // axis, and not swung. A foot standing flat is the same pose on every rig and takes the
    // whole difference; a clavicle's median moves with the motion, so it takes only what
    // exceeds kClavicleMotion.
    if (m.build != Role::Build::None && m.build == c.build) {
      double raise = build_elevation(m, model.poses) - build_elevation(c, g);
      if (m.build == Role::Build::Clavicle)
        raise = raise > 0.0 ? std::max(0.0, raise - kClavicleMotion) : std::min(0.0, raise + kClavicleMotion);
      const dvec3 axis = raising_axis(m, model.poses);
      if (raise != 0.0 && glm::length(axis) > 0.0) link.offset = glm::normalize(link.offset * glm::angleAxis(raise, axis));
      link.build_turned = true;
    }
    link_of_model_[m.joint] = static_cast<int>(links_.size());
    if (link_of_clip_[c.joint] < 0) link_of_clip_[c.joint] = static_cast<int>(links_.size());
    links_.push_back(link);
  }
  // The swings: a link's bone points toward the next part, on both sides.
  for (const auto& [m, c] : pairs) {
    const int i = link_of_model_[m.joint];
    if (i < 0 || links_[i].clip != c.joint || m.next < 0 || c.next < 0 || links_[i].build_turned) continue;
    if (link_of_model_[m.next] < 0) continue;
    links_[i].model_next = m.next;
    links_[i].clip_next = links_[link_of_model_[m.next]].clip;
  }
  for (const Joint& j : ms.joints) model_offsets_.push_back(j.offset);
  // Model joints without a partner keep their mean local rotation.
  model_rest_local_.assign(ms.joints.size(), dquat(1, 0, 0, 0));
  for (int j = 0; j < ms.size(); ++j) {
    const int p = ms.joints[j].parent;
    if (p < 0) continue;
    dquat sum(0, 0, 0, 0);  // the mean of the local rotations over the poses, signs aligned
    for (int f = 0; f < model.poses.frames; ++f) {
      const dquat q = glm::conjugate(model.poses.rotation(f, p)) * model.poses.rotation(f, j);
      sum += glm::dot(q, sum) < 0.0 ? -q : q;
    }
    model_rest_local_[j] = glm::normalize(sum);
  }
  // The chains of unmapped joints between two linked ones. A joint that never turns in the
  // clip (CMU's LHipJoint) is a fixed part of the rig, and one on several chains belongs to
  // none: they keep their rotation.
  std::vector<int> on_chains(cs.joints.size(), 0);
  for (int b = 0; b < cs.size(); ++b) {
    if (link_of_clip_[b] < 0) continue;
    Share share;
    share.below = b;
    int u = cs.joints[b].parent;
    for (; u >= 0 && link_of_clip_[u] < 0; u = cs.joints[u].parent) share.joints.insert(share.joints.begin(), u);
    share.above = u;
    if (u < 0 || share.joints.empty()) continue;
    for (int j : share.joints) ++on_chains[j];
    shares_.push_back(std::move(share));
  }
  const auto turns = [&](int j) {
    for (int f = 1; f < clip.frames(); ++f)
      if (std::abs(glm::dot(clip.local.rotation(f, j), clip.local.rotation(0, j))) < 1.0 - 1e-9) return true;
    return false;
  };
  // A twist bone: its child's direction in its parent's axes stays within kInLine over the clip.
  const auto twist_axis = [&](const Share& share, std::size_t k) {
    const std::size_t next = k + 1 < share.joints.size() ? std::size_t(share.joints[k + 1]) : std::size_t(share.below);
    const dvec3 c = cs.joints[next].offset;
    const int j = share.joints[k];
    if (!(glm::length(c) > kTiny)) return dvec3(0.0);
    const dvec3 first = clip.local.rotation(0, j) * c;
    constexpr double kInLine = 1.0 * 3.14159265358979 / 180.0;
    for (int f = 1; f < clip.frames(); ++f)
      if (glm::dot(clip.local.rotation(f, j) * c, first) < std::cos(kInLine) * glm::dot(c, c)) return dvec3(0.0);
    return glm::normalize(c);
  };
  for (Share& share : shares_) {
    for (std::size_t k = 0; k < share.joints.size(); ++k) share.twist_axis.push_back(twist_axis(share, k));
    for (int j : share.joints) share.shares.push_back(on_chains[j] == 1 && turns(j));
    share.sharing = static_cast<int>(std::count(share.shares.begin(), share.shares.end(), true));
  }
  shares_.erase(std::remove_if(shares_.begin(), shares_.end(), [](const Share& share) { return share.sharing == 0; }),
                shares_.end());
  // A mapped joint the clip holds still in every frame (within kStill of its first: CMU's
  // clavicles and LaFAN1's toes, which their captures never solved) is one the rig does not
  // move, and the model's motion there is not the rig's: it is filled as the joints the mapping
  // leaves are, between its keys (still where they agree). The model still reads it, and the
  // joints below it follow the model. Not the hips, which place the whole body: a rig whose
  // hips hold still turns the body in a joint above them, and the in-between still turns it
  // as the model does.
  still_.assign(cs.joints.size(), false);
  for (int j = 0; j < cs.size(); ++j) {
    bool still = link_of_clip_[j] >= 0 && j != mapping.hips && clip.frames() > 1;
    for (int f = 1; f < clip.frames() && still; ++f)
      still = turn_angle(clip.local.rotation(0, j), clip.local.rotation(f, j)) < kStill;
    still_[static_cast<std::size_t>(j)] = still;
  }
  reads_start_.assign(cs.joints.size(), false);
  for (int j = 0; j < cs.size(); ++j) reads_start_[static_cast<std::size_t>(j)] = link_of_clip_[j] < 0 || still_[j];
  for (const Share& share : shares_) reads_start_[static_cast<std::size_t>(share.below)] = true;

  // The joint whose position channels carry the hips.
  for (int j = mapping.hips; j >= 0 && clip_mover_ < 0; j = cs.joints[j].parent)
    if (moves(cs.joints[j])) clip_mover_ = j;

  // The clip's samples on the model's skeleton (what the IK there measures its feet on), and
  // the lift: the model's standing ankle height less the clip's there (the lower ankle of
  // each sampled frame, its tenth percentile).
  Poses clip_world = g;
  for (dquat& q : clip_world.rotations) q = glm::conjugate(up_) * q;
  for (dvec3& p : clip_world.positions) p = glm::conjugate(up_) * p;
  const Poses local = global_to_local(cs, clip_world);
  Poses model_local(local.frames, ms.size());
  for (int f = 0; f < local.frames; ++f)
    to_model(&local.rotation(f, 0), &local.position(f, 0), &model_local.rotation(f, 0), &model_local.position(f, 0));
  model_samples_ = forward_kinematics(ms, model_local);
  if (model.ankle_ground > 0.0) {
    std::vector<double> low;
    for (int f = 0; f < model_samples_.frames; ++f)
      low.push_back(std::min(model_samples_.position(f, model.mapping.left.foot).y,
                             model_samples_.position(f, model.mapping.right.foot).y));
    std::sort(low.begin(), low.end());
    lift_ = model.ankle_ground - low[low.size() / 10];
    for (dvec3& p : model_samples_.positions) p.y += lift_;
  }
}

void Retarget::to_model(const dquat* rotations, const dvec3* positions, dquat* out_r, dvec3* out_p) const {
  const Skeleton& cs = clip_skeleton_;
  const Skeleton& ms = model_->skeleton;
  // Scratch per thread: this runs for every frame of every window, and a Retarget is shared.
  thread_local std::vector<dquat> cg, mg;
  thread_local std::vector<dvec3> cp, mp;
  frame_fk(cs, rotations, positions, cg, cp);
  for (std::size_t j = 0; j < cg.size(); ++j) cg[j] = up_ * cg[j], cp[j] = up_ * cp[j];

  const int M = ms.size();
  mg.resize(static_cast<std::size_t>(M));
  mp.resize(static_cast<std::size_t>(M));
  const int hips = model_->mapping.hips;
  for (int m = 0; m < M; ++m) {
    const int parent = ms.joints[m].parent;
    const dquat pg = parent < 0 ? dquat(1, 0, 0, 0) : mg[parent];
    const dvec3 pp = parent < 0 ? dvec3(0.0) : mp[parent];
    mp[m] = m == hips ? scale_ * cp[mapping_.hips] + dvec3(0.0, lift_, 0.0) : pp + pg * ms.joints[m].offset;
    // Every joint keeps its bone; the hips' own local position carries the translation.
    out_p[m] = m == hips ? glm::conjugate(pg) * (mp[m] - pp) : ms.joints[m].offset;
    const int li = link_of_model_[m];
    if (li < 0) {
      mg[m] = pg * model_rest_local_[m];
      out_r[m] = model_rest_local_[m];
      continue;
    }
    const Link& l = links_[li];
    mg[m] = cg[l.clip] * l.offset;
    if (l.model_next >= 0) {
      const dvec3 v = chain_vector(ms, m, l.model_next, model_rest_local_.data(), model_offsets_.data());
      mg[m] = shortest_arc(mg[m] * v, cp[l.clip_next] - cp[l.clip]) * mg[m];
    }
    out_r[m] = glm::normalize(glm::conjugate(pg) * mg[m]);
  }
}

// The chain above → u1 … un → below turns by T = Ga⁻¹ Gb; the starting pose's locals give
// T0 = L1 … Ln Lb. The difference D = T T0⁻¹ (in above's axes) is split into m + 1 equal turns
// δ = D^(1/(m+1)), one for each of the m joints that share and one for `below`:
// Gk = Ga δ^c(k) L1 … Lk, c(k) the sharing joints among u1 … uk, i.e. Lk' = Qk⁻¹ δ Qk Lk with
// Qk = L1 … L(k−1); below's local, set by its link, takes the last δ and whatever a twist bone
// leaves. Where the model and the starting pose agree (at the keys) the joints keep their
// rotations.
void Retarget::share_turn(const Share& share, const dquat& above, const dquat& below, dquat* rotations) const {
  dquat start = rotations[share.below];
  for (auto j = share.joints.rbegin(); j != share.joints.rend(); ++j) start = rotations[*j] * start;
  const dquat turn = glm::normalize(glm::conjugate(above) * below);
  const dquat d = glm::normalize(turn * glm::conjugate(start));
  const dquat step = slerp_shorter_arc(dquat(1, 0, 0, 0), d, 1.0 / double(share.sharing + 1));
  dquat q(1, 0, 0, 0);
  for (std::size_t k = 0; k < share.joints.size(); ++k) {
    const int j = share.joints[k];
    const dquat given = rotations[j];
    const dvec3& axis = share.twist_axis[k];
    if (share.shares[k]) {
      // In the joint's own axes: Lk⁻¹ Qk⁻¹ δ Qk Lk; a twist bone instead turns about its bone by
      // its share of how much more T twists about that bone than T0 does (a swing-twist split).
      const dquat frame = q * given;
      dquat own = glm::conjugate(frame) * step * frame;
      if (glm::dot(axis, axis) > 0.0) {
        const dvec3 bone = frame * axis;  // in above's axes
        const auto twist = [&](const dquat& r) { return 2.0 * std::atan2(glm::dot(dvec3(r.x, r.y, r.z), bone), r.w); };
        const double more = std::remainder(twist(turn) - twist(start), 2.0 * 3.14159265358979323846);
        own = glm::angleAxis(more / double(share.sharing + 1), axis);
      }
      rotations[j] = glm::normalize(given * own);
    }
    q = q * given;
  }
}

void Retarget::from_model(const dquat* model_r, const dvec3* model_p, dquat* rotations, dvec3* positions) const {
  const Skeleton& cs = clip_skeleton_;
  const Skeleton& ms = model_->skeleton;
  thread_local std::vector<dquat> mg, g;
  thread_local std::vector<dvec3> mp, p;
  frame_fk(ms, model_r, model_p, mg, mp);

  // A linked clip joint's global rotation: its model part's, through the offset, swung so
  // that its bone points where the model's does (through the locals below it as they are).
  const auto turn = [&](int clip_joint) {
    const Link& l = links_[link_of_clip_[clip_joint]];
    const dquat r = mg[l.model] * glm::conjugate(l.offset);
    if (l.clip_next < 0) return r;
    const dvec3 v = chain_vector(cs, clip_joint, l.clip_next, rotations, positions);
    return shortest_arc(r * v, mp[l.model_next] - mp[l.model]) * r;
  };
  thread_local std::vector<std::pair<const Share*, dquat>> below;
  thread_local std::vector<dquat> given;
  const int J = cs.size();
  g.resize(static_cast<std::size_t>(J));
  p.resize(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) {
    const int parent = cs.joints[j].parent;
    const dquat pg = parent < 0 ? up_ : g[parent];
    p[j] = parent < 0 ? up_ * positions[j] : p[parent] + g[parent] * positions[j];
    const int li = link_of_clip_[j];
    if (li < 0 || still_[static_cast<std::size_t>(j)]) {
      g[j] = pg * rotations[j];
      continue;
    }
    g[j] = turn(j);
    // The joints sharing a turn below this one depend on it, and its swing on them: a few
    // rounds settle both (a pose the model reproduces exactly is a fixed point).
    below.clear();
    given.clear();
    for (const Share& share : shares_)
      if (share.above == j) {
        below.emplace_back(&share, turn(share.below));
        for (int u : share.joints) given.push_back(rotations[u]);
      }
    for (int round = 0; round < 3 && !below.empty(); ++round) {
      std::size_t k = 0;
      for (const auto& [share, to] : below) {
        for (int u : share->joints) rotations[u] = given[k++];
        share_turn(*share, g[j], to, rotations);
      }
      if (round < 2) g[j] = turn(j);
    }
    rotations[j] = glm::normalize(glm::conjugate(pg) * g[j]);
  }
  // The hips' translation: the model's, unscaled, moved into the joint that carries it.
  if (clip_mover_ >= 0) {
    const dvec3 delta = (mp[model_->mapping.hips] - dvec3(0.0, lift_, 0.0)) / scale_ - p[mapping_.hips];
    const int parent = cs.joints[clip_mover_].parent;
    const dquat pg = parent < 0 ? up_ : g[parent];
    positions[clip_mover_] += glm::conjugate(pg) * delta;
  }
}

}  // namespace silk
