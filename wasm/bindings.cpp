// The core's JavaScript interface (embind), wrapped for users by web/silk.js.
//
// Two rules hold at this boundary:
//  * Frames cross as typed arrays, frame-major (element f · joints + j): rotations as 4 numbers
//    (w, x, y, z), positions as 3. Never an object or a string per frame.
//  * No C++ exception crosses it: Emscripten would hand JavaScript a bare pointer. Every entry
//    point that can fail runs its body under guarded(), which catches the exception and
//    returns null; lastError() then gives the core's message (one sentence, naming the input:
//    "walk.bvh:12: expected ..."), and web/core.js throws it as a JavaScript Error. Nothing is
//    thrown through JavaScript frames, so nothing on the wasm side leaks.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/edit.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/metrics.hpp"
#include "silk/model_file.hpp"
#include "silk/plan.hpp"
#include "silk/profile.hpp"
#include "silk/retarget.hpp"

namespace {

using emscripten::val;

std::string g_last_error;

/// Runs `body` (which returns a val); on an exception returns null and keeps its message.
template <class Body>
val guarded(Body&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    g_last_error = e.what();
  } catch (...) {
    g_last_error = "the SILK core failed with an unknown error";
  }
  return val::null();
}

std::string last_error() { return g_last_error; }

// ---- typed arrays -------------------------------------------------------------------------

/// A JavaScript typed array holding a copy of `values` (Float64Array for double, ...).
template <class T>
val typed_array(const std::vector<T>& values) {
  return val(emscripten::typed_memory_view(values.size(), values.data())).call<val>("slice");
}

std::vector<double> flat_rotations(const std::vector<silk::dquat>& rotations) {
  std::vector<double> out;
  out.reserve(rotations.size() * 4);
  for (const silk::dquat& q : rotations) out.insert(out.end(), {q.w, q.x, q.y, q.z});
  return out;
}

std::vector<double> flat_positions(const std::vector<silk::dvec3>& positions) {
  std::vector<double> out;
  out.reserve(positions.size() * 3);
  for (const silk::dvec3& p : positions) out.insert(out.end(), {p.x, p.y, p.z});
  return out;
}

/// The numbers of a JavaScript array or typed array, refused unless there are `expected`.
template <class T>
std::vector<T> numbers(const val& array, std::size_t expected, const std::string& what) {
  std::vector<T> out = emscripten::convertJSArrayToNumberVector<T>(array);
  if (out.size() != expected)
    throw silk::Error(what + ": expected " + std::to_string(expected) + " numbers, found " + std::to_string(out.size()));
  return out;
}

/// Poses of `frames` × `joints` from flat rotations (4 each) and, when given, positions (3 each).
silk::Poses poses_from(const val& rotations, const val& positions, int frames, int joints, const std::string& what) {
  silk::Poses p(frames, joints);
  const std::size_t n = static_cast<std::size_t>(frames) * joints;
  const std::vector<double> r = numbers<double>(rotations, 4 * n, what + " rotations");
  for (std::size_t i = 0; i < n; ++i) p.rotations[i] = silk::dquat(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
  if (!positions.isUndefined() && !positions.isNull()) {
    const std::vector<double> t = numbers<double>(positions, 3 * n, what + " positions");
    for (std::size_t i = 0; i < n; ++i) p.positions[i] = silk::dvec3(t[3 * i], t[3 * i + 1], t[3 * i + 2]);
  }
  return p;
}

// ---- clips --------------------------------------------------------------------------------

bool has_channel(const silk::Joint& joint, silk::Channel::Kind kind) {
  for (const silk::Channel& c : joint.channels)
    if (c.kind == kind) return true;
  return false;
}

val vector3(const silk::dvec3& v) { return typed_array(std::vector<double>{v.x, v.y, v.z}); }

/// Three numbers (x, y, z) from a JavaScript array or typed array.
silk::dvec3 vec3_from(const val& array, const std::string& what) {
  const std::vector<double> v = numbers<double>(array, 3, what);
  return silk::dvec3(v[0], v[1], v[2]);
}

/// The clip's skeleton as a body: its mapping and the retargetings measured from its motion.
/// Copies of a clip and the clips in-betweened from it share one: their skeleton is the same,
/// and a Retarget serves every clip of a skeleton, so an animator's re-in-betweens measure the
/// clip once (docs/retargeting.md). A new mapping starts a new one.
struct Body {
  bool looked = false;  // map_skeleton ran (or a mapping was given)
  std::shared_ptr<const silk::BodyMapping> mapping;  // null: not a humanoid, `error` says why
  std::string error;
  std::string given_by;  // where a given mapping came from; empty for the one found
  struct Measured {
    std::weak_ptr<const silk::SilkModel> model;
    std::string mapping_json;  // a run's own mapping (empty: the body's)
    std::shared_ptr<const silk::Retarget> retarget;  // null: the clip fits the model directly
  };
  std::vector<Measured> retargets;  // newest last
};

/// A clip, with the BVH text it came from (shared by the clips in-betweened from it) so that
/// toBvh() reprints only the frames that changed and keeps every other byte.
class ClipHandle {
 public:
  ClipHandle(silk::Clip clip, std::string name, std::shared_ptr<const std::string> source)
      : clip_(std::move(clip)), name_(std::move(name)), source_(std::move(source)),
        rewrite_(static_cast<std::size_t>(clip_.frames()), false), body_(std::make_shared<Body>()) {
    try {
      profile_ = silk::match_profile(clip_.skeleton);
    } catch (const silk::Error& e) {
      profile_.name = "none";  // no hips found: interpolation still works, SILK cannot
      profile_.message = e.what();
    }
  }

  const silk::Clip& clip() const { return clip_; }
  std::string name() const { return name_; }

  /// The in-betweened clip: same source text, and the filled frames reprinted too.
  ClipHandle derived(silk::Clip clip, const std::vector<bool>& filled) const {
    ClipHandle out(*this);
    out.clip_ = std::move(clip);
    for (std::size_t f = 0; f < filled.size(); ++f) out.rewrite_[f] = out.rewrite_[f] || filled[f];
    return out;
  }

  int joint_count() const { return clip_.skeleton.size(); }
  int frame_count() const { return clip_.frames(); }
  double frame_time() const { return clip_.frame_time; }

  val names() const {
    val out = val::array();
    for (const silk::Joint& j : clip_.skeleton.joints) out.call<void>("push", j.name);
    return out;
  }
  val parents() const { return typed_array(clip_.skeleton.parents()); }
  val offsets() const {
    std::vector<silk::dvec3> offsets;
    for (const silk::Joint& j : clip_.skeleton.joints) offsets.push_back(j.offset);
    return typed_array(flat_positions(offsets));
  }
  val channels() const {
    val out = val::array();
    for (const silk::Joint& j : clip_.skeleton.joints) out.call<void>("push", silk::channel_names(j));
    return out;
  }
  val profile() const {
    val out = val::object();
    out.set("name", profile_.name);
    out.set("known", profile_.known);
    out.set("hip", profile_.hip);
    out.set("forward", typed_array(std::vector<double>{profile_.forward.x, profile_.forward.y, profile_.forward.z}));
    out.set("message", profile_.message);
    return out;
  }

  // Whole clips are copied out: guarded, as a long one may not fit in memory.
  val local_rotations() const { return guarded([&] { return typed_array(flat_rotations(clip_.local.rotations)); }); }
  val local_positions() const { return guarded([&] { return typed_array(flat_positions(clip_.local.positions)); }); }
  /// Forward kinematics, for display: {rotations, positions} of every joint in the world.
  val global_poses() const {
    return guarded([&] {
      const silk::Poses g = silk::forward_kinematics(clip_.skeleton, clip_.local);
      val out = val::object();
      out.set("rotations", typed_array(flat_rotations(g.rotations)));
      out.set("positions", typed_array(flat_positions(g.positions)));
      return out;
    });
  }

  /// Replaces every frame's local poses. A value a BVH file cannot hold is refused (a
  /// non-finite number; a joint without position channels whose position is not its OFFSET; a
  /// joint without rotation channels that is rotated); frames that changed are reprinted by
  /// toBvh(). Positions may be omitted (undefined): they stay as they are.
  val set_local(const val& rotations, const val& positions) {
    return guarded([&] {
      silk::Poses next = poses_from(rotations, positions, clip_.frames(), joint_count(), name_ + ": local");
      if (positions.isUndefined() || positions.isNull()) next.positions = clip_.local.positions;
      std::vector<bool> rewrite = rewrite_;
      for (int f = 0; f < next.frames; ++f) {
        for (int j = 0; j < next.joints; ++j) check_pose(next, f, j);
        for (int j = 0; j < next.joints && !rewrite[f]; ++j)
          rewrite[f] = next.rotation(f, j) != clip_.local.rotation(f, j) || next.position(f, j) != clip_.local.position(f, j);
      }
      clip_.local = std::move(next);  // only once every frame passed
      rewrite_ = std::move(rewrite);
      return val(true);
    });
  }

  /// BVH text as UTF-8 bytes (a Uint8Array): the source text with the changed frames
  /// reprinted, or, when `fresh` (or for a clip that came from no text), the whole clip printed
  /// anew. Bytes, not a string: Emscripten decodes strings with a TextDecoder that drops a
  /// leading byte order mark, and the source's is kept (web/clip.js decodes them keeping it).
  val to_bvh(bool fresh) const {
    return guarded([&] {
      const std::string text = source_ && !fresh ? silk::write_bvh_over(*source_, clip_, rewrite_) : silk::write_bvh(clip_);
      return val(emscripten::typed_memory_view(text.size(), reinterpret_cast<const std::uint8_t*>(text.data()))).call<val>("slice");
    });
  }

  ClipHandle copy() const { return *this; }

  // ---- edits (edit.hpp): in place, as setLocal; the frames they change are reprinted -----

  /// Replaces frame `frame`'s local pose (J rotations, J positions; positions undefined: they
  /// stay). The core's set_pose checks it, naming the joint.
  val set_pose(int frame, const val& rotations, const val& positions) {
    return guarded([&] {
      edit([&] {
        const int J = joint_count();
        const std::vector<double> r = numbers<double>(rotations, 4 * static_cast<std::size_t>(J), "set pose: rotations");
        std::vector<silk::dquat> q(static_cast<std::size_t>(J));
        std::vector<silk::dvec3> p(static_cast<std::size_t>(J));
        for (int j = 0; j < J; ++j) q[j] = silk::dquat(r[4 * j], r[4 * j + 1], r[4 * j + 2], r[4 * j + 3]);
        if (positions.isUndefined() || positions.isNull()) {
          if (frame >= 0 && frame < frame_count())  // otherwise set_pose refuses the frame
            for (int j = 0; j < J; ++j) p[j] = clip_.local.position(frame, j);
        } else {
          const std::vector<double> t = numbers<double>(positions, 3 * static_cast<std::size_t>(J), "set pose: positions");
          for (int j = 0; j < J; ++j) p[j] = silk::dvec3(t[3 * j], t[3 * j + 1], t[3 * j + 2]);
        }
        silk::set_pose(clip_, frame, q, p);
      });
      return val(true);
    });
  }

  /// turn_joint: joint `joint` of `frame` turned by `turn` (w, x, y, z), a rotation in the world.
  val turn_joint(int frame, int joint, const val& turn) {
    return guarded([&] {
      edit([&] {
        const std::vector<double> q = numbers<double>(turn, 4, "turn joint: the turn");
        silk::turn_joint(clip_, frame, joint, silk::dquat(q[0], q[1], q[2], q[3]));
      });
      return val(true);
    });
  }

  /// move_frames about the clip's up axis: its mapping's, +Y for a clip without one.
  val move_frames(int first, int last, const val& pivot, double yaw, const val& shift) {
    return guarded([&] {
      edit([&] {
        const silk::BodyMapping* m = body_mapping();
        const silk::dvec3 up = m ? m->up : silk::dvec3(0, 1, 0);
        silk::move_frames(clip_, first, last, up, vec3_from(pivot, "move frames: the pivot"), yaw,
                          vec3_from(shift, "move frames: the shift"));
      });
      return val(true);
    });
  }

  /// reach with the clip's mapping; `end`: "left hand", "right hand", "left foot" or "right foot".
  val reach(int frame, const std::string& end, const val& target) {
    return guarded([&] {
      edit([&] {
        silk::LimbEnd limb;
        try {
          limb = silk::parse_limb_end(end);
        } catch (const silk::Error& e) {
          throw silk::Error(std::string("reach: ") + e.what());
        }
        const silk::dvec3 to = vec3_from(target, "reach: the target");
        const silk::BodyMapping* m = body_mapping();
        if (!m) throw silk::Error("reach: the skeleton has no body parts to find the " + end + " by: " + body_->error);
        silk::reach(clip_, *m, frame, limb, to);
      });
      return val(true);
    });
  }

  /// The mapping of the body parts (found, or given by setMapping); throws with the reason
  /// when the skeleton is not a humanoid. `which` names the clip in the message.
  const silk::BodyMapping& required_mapping(const std::string& which) const {
    const silk::BodyMapping* m = body_mapping();
    if (!m) throw silk::Error(which + " '" + name_ + "' has no body parts to align: " + body_->error);
    return *m;
  }

  /// A clip made from this one's skeleton (a join): no source text, so toBvh() prints it
  /// whole; its body is this clip's, so its mapping and measured retargetings carry over.
  ClipHandle made(silk::Clip clip, std::string name) const {
    ClipHandle out(*this);
    out.clip_ = std::move(clip);
    out.name_ = std::move(name);
    out.source_ = nullptr;
    out.rewrite_.assign(static_cast<std::size_t>(out.clip_.frames()), false);
    return out;
  }

  /// {mapping, error}: mapping is {parts: [{part, joint, index, reason}], joints: {part:
  /// joint}, up, upVector, forward, json, givenBy}, or null for a skeleton that is not a
  /// humanoid, and error then says why.
  val body() const {
    return guarded([&] {
      const silk::BodyMapping* m = body_mapping();
      val result = val::object();
      result.set("error", body_->error);
      result.set("mapping", val::null());
      if (!m) return result;
      val parts = val::array(), joints = val::object();
      for (const silk::BodyMapping::Part& p : m->parts) {
        const std::string& joint = clip_.skeleton.joints[static_cast<std::size_t>(p.joint)].name;
        val part = val::object();
        part.set("part", p.name);
        part.set("joint", joint);
        part.set("index", p.joint);
        part.set("reason", p.reason);
        parts.call<void>("push", part);
        joints.set(p.name, joint);
      }
      val out = val::object();
      out.set("parts", parts);
      out.set("joints", joints);
      out.set("up", silk::axis_name(m->up));
      out.set("upVector", vector3(m->up));
      out.set("forward", vector3(m->forward));
      out.set("json", silk::mapping_to_json(*m, clip_.skeleton));
      out.set("givenBy", body_->given_by);
      result.set("mapping", out);
      return result;
    });
  }

  /// Maps the skeleton as the JSON text says (errors name `source` and the field), or, for
  /// empty text, as map_skeleton finds it again. Only this clip and what is made from it from
  /// now on see the change.
  val set_mapping(const std::string& json, const std::string& source) {
    return guarded([&] {
      auto body = std::make_shared<Body>();
      if (!json.empty()) {
        body->mapping = std::make_shared<const silk::BodyMapping>(silk::mapping_from_json(json, source, clip_));
        body->looked = true;
        body->given_by = source;
      }
      body_ = std::move(body);
      return val(true);
    });
  }

  /// The retargeting of this clip onto `model`, measured on first use and kept: null where
  /// the clip is the model's skeleton at its rate and no mapping was given. `mapping_json`,
  /// when not empty, is a run's own mapping instead of the clip's. Throws silk::Error for a
  /// skeleton that is not a humanoid, or a bad mapping.
  std::shared_ptr<const silk::Retarget> retarget(const std::shared_ptr<const silk::SilkModel>& model,
                                                 const std::string& mapping_json, const std::string& source) const {
    auto& list = body_->retargets;
    list.erase(std::remove_if(list.begin(), list.end(), [](const Body::Measured& m) { return m.model.expired(); }), list.end());
    for (const Body::Measured& m : list)
      if (m.model.lock() == model && m.mapping_json == mapping_json) return m.retarget;
    std::shared_ptr<const silk::Retarget> r;
    if (!mapping_json.empty()) {
      const silk::BodyMapping given = silk::mapping_from_json(mapping_json, source, clip_);
      r = silk::retarget_for(*model, clip_, &given);
    } else if (!body_->given_by.empty() || !silk::fits_directly(*model, clip_)) {
      // Without a mapping the core finds none again and says why SILK cannot run.
      r = silk::retarget_for(*model, clip_, body_mapping());
    }
    // A few: a user trying mappings on one clip, or models, each measured once.
    if (list.size() >= 4) list.erase(list.begin());
    list.push_back({model, mapping_json, r});
    return r;
  }

 private:
  const silk::BodyMapping* body_mapping() const {
    if (!body_->looked) {
      body_->looked = true;
      try {
        body_->mapping = std::make_shared<const silk::BodyMapping>(silk::map_skeleton(clip_));
      } catch (const silk::Error& e) {
        body_->error = e.what();
      }
    }
    return body_->mapping.get();
  }

  /// Runs an edit of the clip's poses; the frames it changed are reprinted by toBvh(). An
  /// edit that throws leaves the clip as it was (move_frames may have moved one root of
  /// several already), and its message is prefixed with the clip's name.
  template <class Edit>
  void edit(Edit&& change) {
    const silk::Poses before = clip_.local;
    try {
      change();
    } catch (const silk::Error& e) {
      clip_.local = before;
      throw silk::Error(name_ + ": " + e.what());
    } catch (...) {
      clip_.local = before;
      throw;
    }
    for (int f = 0; f < before.frames; ++f)
      for (int j = 0; j < before.joints && !rewrite_[f]; ++j)
        rewrite_[f] = before.rotation(f, j) != clip_.local.rotation(f, j) || before.position(f, j) != clip_.local.position(f, j);
  }

  /// How far from unit length setLocal accepts a rotation (then normalised); web/README.md states it.
  static constexpr double kUnitTolerance = 1e-3;

  void check_pose(silk::Poses& next, int f, int j) const {
    const silk::Joint& joint = clip_.skeleton.joints[static_cast<std::size_t>(j)];
    silk::dquat& q = next.rotation(f, j);
    silk::dvec3& p = next.position(f, j);
    const std::string where = name_ + ": frame " + std::to_string(f) + ", joint '" + joint.name + "'";
    if (!std::isfinite(q.w + q.x + q.y + q.z) || !std::isfinite(p.x + p.y + p.z))
      throw silk::Error(where + ": the pose is not finite");
    // A rotation within kUnitTolerance of unit length is normalised: forward kinematics would
    // scale every bone below it by its squared length, which the file (Euler angles) cannot
    // hold. One the clip already holds is kept bit for bit, so that poses read back from
    // localRotations() change nothing.
    const double length = glm::length(q);
    if (!(std::abs(length - 1.0) <= kUnitTolerance))
      throw silk::Error(where + ": the rotation (w, x, y, z) has length " + std::to_string(length) +
                        ": expected a unit quaternion, length 1 within 0.001");
    if (q != clip_.local.rotation(f, j)) q /= length;
    // What a file cannot hold must be what it implies; within a tolerance (a float32 round
    // trip is no change), and then exactly, so that FK and the file agree.
    if (!has_channel(joint, silk::Channel::Kind::Position)) {
      if (glm::length(p - joint.offset) > 1e-4 * std::max(1.0, glm::length(joint.offset)))
        throw silk::Error(where + ": the joint has no position channels, so its position is its OFFSET");
      p = joint.offset;
    }
    if (!has_channel(joint, silk::Channel::Kind::Rotation)) {
      if (std::abs(q.w) < 1.0 - 1e-6) throw silk::Error(where + ": the joint has no rotation channels, so it cannot rotate");
      q = silk::dquat(1, 0, 0, 0);
    }
  }

  silk::Clip clip_;
  std::string name_;
  std::shared_ptr<const std::string> source_;
  std::vector<bool> rewrite_;
  silk::SkeletonProfile profile_;
  std::shared_ptr<Body> body_;
};

val parse_bvh(std::string text, const std::string& name) {
  return guarded([&] {
    auto source = std::make_shared<const std::string>(std::move(text));
    silk::Clip clip = silk::parse_bvh(*source, name);
    return val(ClipHandle(std::move(clip), name, std::move(source)));
  });
}

// ---- models and in-betweening -------------------------------------------------------------

/// A parsed .safetensors model, shared by the engines made from it.
struct ModelHandle {
  std::shared_ptr<const silk::SilkModel> model;
  // The model's rig, which joins of other rigs retarget through: made on first use (model_rig
  // throws for a model whose skeleton is not a humanoid) and kept, as joins repeat.
  std::shared_ptr<std::shared_ptr<const silk::ModelRig>> rig = std::make_shared<std::shared_ptr<const silk::ModelRig>>();

  std::shared_ptr<const silk::ModelRig> model_rig() const {
    if (!*rig) *rig = std::make_shared<const silk::ModelRig>(silk::model_rig(*model));
    return *rig;
  }

  val info() const {
    const silk::SilkModel& m = *model;
    val out = val::object();
    out.set("source", m.source);
    out.set("preset", m.preset);
    out.set("profile", m.profile_name);
    out.set("joints", static_cast<int>(m.joints.size()));
    out.set("context", m.context);
    out.set("velocityMode", silk::to_string(m.velocity_mode));
    out.set("outputMode", silk::to_string(m.output_mode));
    out.set("layers", m.network.layers);
    out.set("heads", m.network.heads);
    out.set("dModel", m.network.d_model);
    out.set("dFF", m.network.d_ff);
    out.set("dIn", m.network.d_in);
    out.set("dOut", m.network.d_out);
    out.set("training", m.training);
    return out;
  }
};

val parse_model(const std::string& bytes, const std::string& name) {
  return guarded([&] {
    return val(ModelHandle{std::make_shared<const silk::SilkModel>(silk::parse_model_file(bytes, name))});
  });
}

std::vector<int> keys_from(const val& keys) { return emscripten::convertJSArrayToNumberVector<int>(keys); }

/// Gaps as an Int32Array of (start key, target) pairs.
val gap_pairs(const std::vector<silk::Gap>& gaps) {
  std::vector<int> pairs;
  for (const silk::Gap& g : gaps) pairs.insert(pairs.end(), {g.start_key, g.target});
  return typed_array(pairs);
}

/// {clip, filled: Uint8Array (per frame, 1 where in-betweened), gaps and skipped (gaps left as
/// they are): Int32Array (start key, target) pairs, ms: the core's time}.
val result_object(const ClipHandle& input, silk::InbetweenResult&& r, double ms) {
  std::vector<std::uint8_t> filled(r.filled.begin(), r.filled.end());
  val out = val::object();
  out.set("filled", typed_array(filled));
  out.set("gaps", gap_pairs(r.gaps));
  out.set("skipped", gap_pairs(r.skipped));
  out.set("ms", ms);
  out.set("retargeting", r.retargeting);
  out.set("clip", val(input.derived(std::move(r.clip), r.filled)));
  return out;
}

/// One method with its network built once (for up to max_gap frames), kept between runs: an
/// animator moving keys re-in-betweens many times. Its options share the model with the
/// JavaScript handle it came from, so either may be disposed of first.
class EngineHandle {
 public:
  explicit EngineHandle(const silk::InbetweenOptions& options) : inbetweener_(options) {}

  /// `mapping_json`: this run's own mapping (empty: the clip's), SILK only; its errors name
  /// `mapping_source`.
  val run(const ClipHandle& clip, const val& keys, const std::string& mapping_json, const std::string& mapping_source) {
    return guarded([&] {
      const auto started = std::chrono::steady_clock::now();
      const silk::InbetweenOptions& options = inbetweener_.options();
      std::shared_ptr<const silk::Retarget> retarget;
      if (options.model && options.method == silk::InbetweenMethod::Silk)
        retarget = clip.retarget(options.model, mapping_json, mapping_source);
      silk::InbetweenResult r = inbetweener_.run(clip.clip(), keys_from(keys), nullptr, std::move(retarget));
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
      return result_object(clip, std::move(r), ms);
    });
  }

 private:
  silk::Inbetweener inbetweener_;
};

/// `model` may be null for interp and zero. `ik`: "off", "limbs" or "limbs+feet" (silk only).
val create_engine(const val& model, const std::string& method, int max_gap, const std::string& ik, bool skip_long_gaps,
                  bool mirror) {
  return guarded([&] {
    silk::InbetweenOptions options;
    options.method = silk::parse_inbetween_method(method);
    options.max_gap = max_gap;
    options.skip_long_gaps = skip_long_gaps;
    options.ik = silk::parse_ik_mode(ik);
    options.mirror = mirror;
    if (!model.isNull() && !model.isUndefined()) options.model = model.as<const ModelHandle&>().model;
    return val(EngineHandle(options));
  });
}

/// A SILK run whose network runs in JavaScript (ONNX Runtime Web): tokens() out, apply() in.
class StepsHandle {
 public:
  StepsHandle(std::shared_ptr<const silk::SilkModel> model, const ClipHandle& clip, const std::vector<int>& keys,
              const silk::InbetweenOptions& options)
      : model_(std::move(model)), input_(std::make_shared<const ClipHandle>(clip)),
        steps_(*model_, input_->clip(), keys, options),
        started_(std::chrono::steady_clock::now()) {}

  bool done() const { return steps_.done(); }
  int token_count() const { return steps_.token_count(); }
  val tokens() const { return typed_array(steps_.tokens()); }
  val apply(const val& output) {
    return guarded([&] {
      const std::size_t expected = static_cast<std::size_t>(token_count()) * model_->network.d_out;
      steps_.apply(numbers<float>(output, expected, "the network's output").data());
      return val(true);
    });
  }
  /// The result, once done() (ms: from the start to now, the network's time included).
  val result() {
    return guarded([&] {
      if (!done()) throw silk::Error("the run has gaps left to fill");
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_).count();
      return result_object(*input_, steps_.take_result(), ms);
    });
  }

 private:
  // The steps read both until the last gap; on the heap, so that moving this handle keeps them.
  std::shared_ptr<const silk::SilkModel> model_;
  std::shared_ptr<const ClipHandle> input_;  // a copy: JavaScript may dispose of its clip meanwhile
  silk::InbetweenSteps steps_;
  std::chrono::steady_clock::time_point started_;
};

/// `mapping_json`: the run's own mapping (empty: the clip's); its errors name `mapping_source`.
val create_steps(const ModelHandle& model, const ClipHandle& clip, const val& keys, int max_gap, bool skip_long_gaps,
                 const std::string& ik, bool mirror, const std::string& mapping_json, const std::string& mapping_source) {
  return guarded([&] {
    silk::InbetweenOptions options;
    options.max_gap = max_gap;
    options.skip_long_gaps = skip_long_gaps;
    options.ik = silk::parse_ik_mode(ik);
    options.mirror = mirror;
    const std::vector<int> list = keys_from(keys);
    options.retarget = clip.retarget(model.model, mapping_json, mapping_source);
    return val(StepsHandle(model.model, clip, list, options));
  });
}

/// join_clips: {clip (named `name`, a's skeleton and body), keys: Int32Array, transitionStart,
/// transitionFrames}. `model` (may be null) gives the rig that a second clip of another
/// skeleton is retargeted through; for one of a's skeleton it is not needed, nor made.
val join_clips(const ClipHandle& a, const ClipHandle& b, int transition, const val& model, const std::string& name) {
  return guarded([&] {
    const silk::BodyMapping& am = a.required_mapping("join: the first clip");
    const silk::BodyMapping& bm = b.required_mapping("join: the second clip");
    // The skeleton test join_clips makes (joint names and parents), so that a model whose rig
    // cannot be made does not stop a join that never needs it.
    const silk::Skeleton &sa = a.clip().skeleton, &sb = b.clip().skeleton;
    std::shared_ptr<const silk::ModelRig> rig;
    if (sa.names() != sb.names() || sa.parents() != sb.parents()) {
      if (model.isNull() || model.isUndefined())
        throw silk::Error("join: '" + b.name() + "' is of another skeleton than '" + a.name() +
                          "', and joining other rigs retargets through the model's skeleton: no model is loaded");
      rig = model.as<const ModelHandle&>().model_rig();
    }
    silk::JoinedClips j = silk::join_clips(a.clip(), am, b.clip(), bm, transition, std::move(rig));
    val out = val::object();
    out.set("keys", typed_array(j.keys));
    out.set("transitionStart", j.transition_start);
    out.set("transitionFrames", j.transition_frames);
    out.set("clip", val(a.made(std::move(j.clip), name)));
    return out;
  });
}

/// The core's own defaults, which the package reads instead of restating them: the model's
/// frame rate, the context of a model-less run and the longest gap SILK fills.
val defaults() {
  val out = val::object();
  out.set("modelFps", silk::kModelFps);
  out.set("context", silk::WindowShape{}.context);
  out.set("maxGap", silk::kDefaultMaxGap);
  out.set("mirror", silk::kDefaultMirror);
  return out;
}

val limits_object(const silk::ClipLimits& limits) {
  val out = val::object();
  out.set("fps", limits.fps);
  out.set("context", limits.context);
  out.set("maxGap", limits.max_gap);
  return out;
}

/// SILK's limits ({fps, context, maxGap}) in the frames of a clip of `frame_time` seconds.
val clip_limits(double frame_time, int context, int max_gap) {
  return guarded([&] { return limits_object(silk::clip_limits(frame_time, context, max_gap)); });
}

/// plan_inbetween for a clip of `frames` frames: {limits, gaps: [{startKey, target, length,
/// modelFrames, usable, reason, contextBeforeClip, contextNotKeys: Int32Array}], filled,
/// unusable}. `model` may be null (interp and zero, or no model loaded).
val plan(const val& model, int frames, double frame_time, const val& keys, const std::string& method, int max_gap) {
  return guarded([&] {
    silk::InbetweenOptions options;
    options.method = silk::parse_inbetween_method(method);
    options.max_gap = max_gap;
    if (!model.isNull() && !model.isUndefined()) options.model = model.as<const ModelHandle&>().model;
    const silk::InbetweenPlan p = silk::plan_inbetween(frames, frame_time, keys_from(keys), options);
    val gaps = val::array();
    for (const silk::PlannedGap& g : p.gaps) {
      val gap = val::object();
      gap.set("startKey", g.gap.start_key);
      gap.set("target", g.gap.target);
      gap.set("length", g.gap.length());
      gap.set("modelFrames", g.model_frames);
      gap.set("usable", g.usable);
      gap.set("reason", g.reason);
      gap.set("contextBeforeClip", g.context_before_clip);
      gap.set("contextNotKeys", typed_array(g.context_not_keys));
      gaps.call<void>("push", gap);
    }
    val out = val::object();
    out.set("limits", limits_object(p.limits));
    out.set("gaps", gaps);
    out.set("filled", p.filled);
    out.set("unusable", p.unusable);
    return out;
  });
}

/// Whether SILK runs on the clip as it is (the model's skeleton at 30 fps): no retargeting.
bool fits_directly(const ModelHandle& model, const ClipHandle& clip) { return silk::fits_directly(*model.model, clip.clip()); }

/// Whether SILK runs on the clip and how, decided as a run decides it (the retargeting it
/// would use, measured now and kept for the run): {runs, direct (no retargeting), reason (why
/// it does not run)}.
val silk_fit(const ModelHandle& model, const ClipHandle& clip) {
  return guarded([&] {
    val out = val::object();
    out.set("runs", true);
    out.set("reason", std::string());
    try {
      out.set("direct", !clip.retarget(model.model, "", "clip.mapping"));
    } catch (const silk::Error& e) {
      out.set("runs", false);
      out.set("direct", false);
      out.set("reason", std::string(e.what()));
    }
    return out;
  });
}

/// The IK settings' names (off, limbs, limbs+feet) and the default one.
val ik_modes() {
  val names = val::array();
  for (const std::string& name : silk::ik_mode_names()) names.call<void>("push", name);
  return names;
}
std::string default_ik_mode() { return silk::to_string(silk::kDefaultIkMode); }

val parse_keys(const std::string& text, int frames) {
  return guarded([&] { return typed_array(silk::parse_keys(text, frames)); });
}

// ---- metrics (global poses of S windows × L frames, window-major) --------------------------

int frames_of(const val& array, int joints, int per_joint, const char* metric) {
  const int n = array["length"].as<int>();
  if (joints <= 0 || n <= 0 || n % (joints * per_joint) != 0)
    throw silk::Error(std::string(metric) + ": " + std::to_string(n) + " numbers are not whole frames of " +
                      std::to_string(joints) + " joints");
  return n / (joints * per_joint);
}

val l2q(const val& truth, const val& prediction, int joints) {
  return guarded([&] {
    const int frames = frames_of(truth, joints, 4, "L2Q");
    return val(silk::l2q(poses_from(truth, val::undefined(), frames, joints, "L2Q truth"),
                         poses_from(prediction, val::undefined(), frames, joints, "L2Q prediction")));
  });
}

val l2p(const val& truth, const val& prediction, int joints, const val& std_per_coordinate) {
  return guarded([&] {
    const int frames = frames_of(truth, joints, 3, "L2P");
    silk::Poses t(frames, joints), p(frames, joints);
    const std::size_t n = static_cast<std::size_t>(frames) * joints;
    const std::vector<double> a = numbers<double>(truth, 3 * n, "L2P truth");
    const std::vector<double> b = numbers<double>(prediction, 3 * n, "L2P prediction");
    const std::vector<double> s = numbers<double>(std_per_coordinate, 3 * static_cast<std::size_t>(joints), "L2P std");
    std::vector<silk::dvec3> sigma;
    for (int j = 0; j < joints; ++j) sigma.emplace_back(s[3 * j], s[3 * j + 1], s[3 * j + 2]);
    for (std::size_t i = 0; i < n; ++i) {
      t.positions[i] = silk::dvec3(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
      p.positions[i] = silk::dvec3(b[3 * i], b[3 * i + 1], b[3 * i + 2]);
    }
    return val(silk::l2p(t, p, sigma));
  });
}

val npss(const val& truth, const val& prediction, int joints, int window_length) {
  return guarded([&] {
    const int frames = frames_of(truth, joints, 4, "NPSS");
    return val(silk::npss(poses_from(truth, val::undefined(), frames, joints, "NPSS truth"),
                          poses_from(prediction, val::undefined(), frames, joints, "NPSS prediction"), window_length));
  });
}

}  // namespace

EMSCRIPTEN_BINDINGS(silk_core) {
  using namespace emscripten;
  function("lastError", &last_error);
  function("parseBvh", &parse_bvh);
  function("parseModel", &parse_model);
  function("parseKeys", &parse_keys);
  function("createEngine", &create_engine);
  function("createSteps", &create_steps);
  function("defaults", &defaults);
  function("clipLimits", &clip_limits);
  function("plan", &plan);
  function("fitsDirectly", &fits_directly);
  function("silkFit", &silk_fit);
  function("ikModes", &ik_modes);
  function("defaultIkMode", &default_ik_mode);
  function("joinClips", &join_clips);
  function("l2q", &l2q);
  function("l2p", &l2p);
  function("npss", &npss);

  class_<ClipHandle>("Clip")
      .function("name", &ClipHandle::name)
      .function("jointCount", &ClipHandle::joint_count)
      .function("frameCount", &ClipHandle::frame_count)
      .function("frameTime", &ClipHandle::frame_time)
      .function("names", &ClipHandle::names)
      .function("parents", &ClipHandle::parents)
      .function("offsets", &ClipHandle::offsets)
      .function("channels", &ClipHandle::channels)
      .function("profile", &ClipHandle::profile)
      .function("localRotations", &ClipHandle::local_rotations)
      .function("localPositions", &ClipHandle::local_positions)
      .function("globalPoses", &ClipHandle::global_poses)
      .function("setLocal", &ClipHandle::set_local)
      .function("setPose", &ClipHandle::set_pose)
      .function("turnJoint", &ClipHandle::turn_joint)
      .function("moveFrames", &ClipHandle::move_frames)
      .function("reach", &ClipHandle::reach)
      .function("toBvh", &ClipHandle::to_bvh)
      .function("body", &ClipHandle::body)
      .function("setMapping", &ClipHandle::set_mapping)
      .function("copy", &ClipHandle::copy);
  class_<ModelHandle>("Model").function("info", &ModelHandle::info);
  class_<EngineHandle>("Engine").function("run", &EngineHandle::run);
  class_<StepsHandle>("Steps")
      .function("done", &StepsHandle::done)
      .function("tokenCount", &StepsHandle::token_count)
      .function("tokens", &StepsHandle::tokens)
      .function("apply", &StepsHandle::apply)
      .function("result", &StepsHandle::result);
}
