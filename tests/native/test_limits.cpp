// Limits and degenerate values: what the core does at the edges rather than in the middle.
//
// - claims the input cannot back (10^9 frames) are refused before anything is allocated;
// - deep hierarchies never recurse (a chain of 1024 joints, and 100,000 with the limit raised);
// - NaN and infinity are refused with the line they are on;
// - zero-length bones and zero or badly scaled quaternions give finite, defined results;
// - write_bvh_file never loses a file: no half-written file, no silent replacement.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/profile.hpp"
#include "silk/rotation.hpp"
#include "test_support.hpp"

#if defined(__GLIBC__)
#include <dlfcn.h>
#endif

namespace fs = std::filesystem;
using silk::Axis;
using silk::Clip;
using silk::dmat3;
using silk::dquat;
using silk::dvec3;

namespace {

const silk::EulerOrder kOrders[] = {{Axis::X, Axis::Y, Axis::Z}, {Axis::X, Axis::Z, Axis::Y},
                                    {Axis::Y, Axis::X, Axis::Z}, {Axis::Y, Axis::Z, Axis::X},
                                    {Axis::Z, Axis::X, Axis::Y}, {Axis::Z, Axis::Y, Axis::X}};

// Peak resident memory of this process so far, in MiB.
double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

// The message of the silk::Error that parsing `text` throws, or "" when it parses.
std::string parse_error(const std::string& text, const silk::BvhReadOptions& options = {}) {
  try {
    silk::parse_bvh(text, "test.bvh", options);
  } catch (const silk::Error& e) {
    return e.what();
  }
  return "";
}

// Hips (6 channels) with a Spine (3 channels, End Site), `frames` motion lines.
// Lines: 1 HIERARCHY ... 4 OFFSET of Hips, 8 OFFSET of Spine, 12 End Site OFFSET,
// 16 MOTION, 17 Frames:, 18 Frame Time:, 19 and on the motion.
std::string two_joints(const std::string& frames_claim = "2", int frames = 2,
                       const std::string& spine_offset = "0 10 0") {
  std::string s =
      "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      "\tJOINT Spine\n\t{\n\t\tOFFSET " + spine_offset + "\n\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n"
      "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: " + frames_claim + "\nFrame Time: 0.033333\n";
  for (int f = 0; f < frames; ++f) s += std::to_string(f) + " 90 0 10 0 0 5 0 0\n";
  return s;
}

// `joints` joints: a chain (each the child of the one before) or a fan (all children of the
// root). The root has 6 channels; the others 3, or none when `channels` is false.
std::string hierarchy(int joints, bool chain, bool channels = true) {
  std::string s = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  for (int j = 1; j < joints; ++j) {
    s += "JOINT j" + std::to_string(j) + "\n{\nOFFSET 0 1 0\n";
    if (channels) s += "CHANNELS 3 Zrotation Yrotation Xrotation\n";
    if (!chain) s += "}\n";
  }
  s += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int j = 0; j < (chain ? joints : 1); ++j) s += "}\n";
  return s;
}

std::string with_motion(const std::string& header, int values, int frames) {
  std::string s = header + "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.033333\n";
  for (int f = 0; f < frames; ++f) {
    for (int v = 0; v < values; ++v) s += std::to_string((f + 1) * (v % 7)) + " ";
    s += "\n";
  }
  return s;
}

bool finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const dquat& q) { return std::isfinite(q.w) && finite(dvec3(q.x, q.y, q.z)); }
bool finite(const dmat3& m) { return finite(m[0]) && finite(m[1]) && finite(m[2]); }
bool is_unit(const dquat& q) { return std::abs(glm::length(q) - 1.0) < 1e-12; }
double quat_distance(const dquat& a, const dquat& b) { return std::min(glm::length(a - b), glm::length(a + b)); }
double mat_distance(const dmat3& a, const dmat3& b) {
  double d = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) d = std::max(d, std::abs(a[c][r] - b[c][r]));
  return d;
}
bool is_rotation(const dmat3& m) {
  return finite(m) && mat_distance(glm::transpose(m) * m, dmat3(1.0)) < 1e-12 &&
         std::abs(glm::determinant(m) - 1.0) < 1e-12;
}


Clip small_clip(int frames, double x) {
  Clip clip = silk::parse_bvh(two_joints(), "small.bvh");
  clip.local = silk::Poses(frames, 2);
  for (int f = 0; f < frames; ++f) {
    clip.local.position(f, 0) = dvec3(x, f, 0.0);
    clip.local.position(f, 1) = clip.skeleton.joints[1].offset;
  }
  return clip;
}

}  // namespace

#if defined(__GLIBC__)
// A seam for the race of write_bvh_file: this executable's own rename, renameat2 and link
// (the library and libstdc++ call these, not glibc's) pass through to glibc's, except that
// with seam.target set the file `target` appears just before one of them gives that name
// (as when another process creates it between write_bvh_file's check and its taking the
// name), and seam.fail then makes them fail as a file system without that operation does.
struct Seam {
  enum class Fail { None, NoReplaceUnsupported, NoHardLinks };
  std::string target;
  Fail fail = Fail::None;
  bool appeared = false;
};
Seam seam;

namespace {
void appear(const char* name) {
  if (seam.target.empty() || seam.target != name) return;
  const int fd = ::open(name, O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) return;
  seam.appeared = ::write(fd, "someone else's", 14) == 14;
  ::close(fd);
}
template <class F>
F glibc(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}
}  // namespace

extern "C" int rename(const char* from, const char* to) noexcept {
  appear(to);
  return glibc<int (*)(const char*, const char*)>("rename")(from, to);
}
extern "C" int renameat2(int from_dir, const char* from, int to_dir, const char* to, unsigned flags) noexcept {
  appear(to);
  if (seam.fail != Seam::Fail::None && (flags & RENAME_NOREPLACE)) {
    errno = EINVAL;
    return -1;
  }
  return glibc<int (*)(int, const char*, int, const char*, unsigned)>("renameat2")(from_dir, from, to_dir, to, flags);
}
extern "C" int link(const char* from, const char* to) noexcept {
  appear(to);
  if (seam.fail == Seam::Fail::NoHardLinks) {
    errno = EPERM;
    return -1;
  }
  return glibc<int (*)(const char*, const char*)>("link")(from, to);
}
#endif

// --- Claims the input cannot back --------------------------------------------------------

TEST_CASE("a header claiming 10^9 frames is refused at once, without allocating for them") {
  const double before = peak_rss_mib();
  const std::string error = parse_error(two_joints("1000000000"));
  CHECK_THAT(error, Catch::StartsWith("test.bvh:17: ") && Catch::Contains("1000000000 frames"));
  // 10^9 frames of 2 joints would be 112 GB of poses.
  CHECK(peak_rss_mib() - before < 32.0);

  CHECK_THAT(parse_error(two_joints("2147483648")), Catch::StartsWith("test.bvh:17: "));
  CHECK_THAT(parse_error(two_joints("99999999999999999999")), Catch::Contains("expected a frame count"));
}

TEST_CASE("blank lines and joints without channels do not buy an allocation for a false claim") {
  // 1024 joints of which only the root has channels, Frames: 10000 and 130 KB of blank lines:
  // enough text for the claim's minimum of 2 bytes per value, but no motion line at all.
  // Allocating for the claim would take 10000 x 1024 x 56 bytes = 573 MB.
  const std::string header = hierarchy(1024, false, false);
  const std::string text = header + "MOTION\nFrames: 10000\nFrame Time: 0.033333\n" +
                           std::string(130000, '\n') + "0 0 0 0 0 0\n";
  const double before = peak_rss_mib();
  const std::string error = parse_error(text);
  CHECK_THAT(error, Catch::Contains("expected 10000 motion lines as Frames: says, found 1"));
  CHECK(peak_rss_mib() - before < 64.0);

  // The same with the motion there parses, into exactly the frames claimed.
  const Clip clip = silk::parse_bvh(with_motion(header, 6, 30), "fan.bvh");
  CHECK(clip.frames() == 30);
  CHECK(clip.local.rotations.size() == 30u * 1024u);
}

TEST_CASE("the poses a file may claim are capped, joints without channels included") {
  // 1024 joints, only the root with channels: each motion line is 6 values (12 bytes) yet
  // 1024 poses (57 KB). Without a cap of its own, a 512 MB file of such lines would make
  // the reader allocate 2.4 TB. The cap is checked against Frames: before allocating.
  const std::string header = hierarchy(1024, false, false);
  silk::BvhReadOptions options;
  CHECK(options.max_poses == (std::size_t(1) << 24));
  options.max_poses = 20 * 1024;
  std::string error = parse_error(with_motion(header, 6, 21), options);
  // Line of Frames: the hierarchy's lines, MOTION, then Frames:.
  const int frames_line = static_cast<int>(std::count(header.begin(), header.end(), '\n')) + 2;
  CHECK_THAT(error, Catch::StartsWith("test.bvh:" + std::to_string(frames_line) + ": ") &&
                        Catch::Contains("expected at most 20480 poses (frames x joints, BvhReadOptions::max_poses)") &&
                        Catch::Contains("Frames: 21 of 1024 joints, 21504 poses"));
  CHECK(silk::parse_bvh(with_motion(header, 6, 20), "fan.bvh", options).frames() == 20);

  // With the default, a claim past 2^24 poses is refused at once, before the lines are read:
  // 16385 frames of 1024 joints (940 MB of poses) in 200 KB of text.
  const double before = peak_rss_mib();
  error = parse_error(with_motion(header, 6, 16385));
  CHECK_THAT(error, Catch::StartsWith("test.bvh:" + std::to_string(frames_line) + ": ") &&
                        Catch::Contains("16778240 poses"));
  CHECK(peak_rss_mib() - before < 64.0);
}

TEST_CASE("every real file passes the reader's default limits") {
  // The limits' defaults leave room for every capture in the project's data.
  std::vector<std::string> files = silk::test::list_files(silk::test::shared_data("cmu"), ".bvh");
  for (const std::string& f : silk::test::list_files(silk::test::shared_data("lafan1-excerpts"), ".bvh")) files.push_back(f);
  for (const std::string& f : silk::test::list_files(silk::test::source_path("samples/bandai"), ".bvh")) files.push_back(f);
  REQUIRE(files.size() >= 9);
  for (const std::string& f : files) {
    INFO(f);
    const Clip clip = silk::read_bvh_file(f);
    CHECK(static_cast<std::size_t>(clip.frames()) * static_cast<std::size_t>(clip.skeleton.size()) <
          silk::BvhReadOptions{}.max_poses / 100);
  }
}

TEST_CASE("a long joint name with many children costs its length once, not once per child") {
  // Copying the root's 16 MB name at every token of its 1023 children would move 16 GB:
  // with the children, reading must take about as long as without them. The quadratic
  // version took 400 times as long; the margin below leaves room for a noisy machine.
  const std::string name(16 << 20, 'n');
  double seconds[2] = {0.0, 0.0};
  for (const int children : {0, 1023}) {
    std::string text = "HIERARCHY\nROOT " + name + "\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n";
    for (int j = 1; j <= children; ++j) text += "JOINT j" + std::to_string(j) + " { OFFSET 0 1 0 }\n";
    text += "}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n0 0 0\n";
    const auto start = std::chrono::steady_clock::now();
    const Clip clip = silk::parse_bvh(text, "long.bvh");
    seconds[children > 0] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    CHECK(clip.skeleton.size() == children + 1);
    CHECK(clip.skeleton.joints[0].name.size() == name.size());
  }
  INFO("without children " << seconds[0] << " s, with 1023 " << seconds[1] << " s");
  CHECK(seconds[1] < 20.0 * seconds[0] + 2.0);
}

// --- Deep hierarchies ----------------------------------------------------------------------

TEST_CASE("a chain of 1024 joints: read, FK, IK, profile, write and read back, no recursion") {
  const std::string text = with_motion(hierarchy(1024, true), 3 + 3 * 1024, 2);
  const Clip clip = silk::parse_bvh(text, "chain.bvh");
  REQUIRE(clip.skeleton.size() == 1024);
  CHECK(clip.skeleton.joints[1023].parent == 1022);

  const silk::Poses global = silk::forward_kinematics(clip.skeleton, clip.local);
  for (std::size_t i = 0; i < global.positions.size(); ++i) REQUIRE(finite(global.positions[i]));
  const silk::Poses local = silk::global_to_local(clip.skeleton, global);
  double worst = 0.0;
  for (std::size_t i = 0; i < local.rotations.size(); ++i)
    worst = std::max(worst, quat_distance(local.rotations[i], clip.local.rotations[i]));
  CHECK(worst < 1e-9);

  // No left and right legs: the heuristic refuses, with a silk::Error.
  CHECK_THROWS_AS(silk::match_profile(clip.skeleton), silk::Error);

  const Clip again = silk::parse_bvh(silk::write_bvh(clip), "again.bvh");
  CHECK(again.skeleton.size() == 1024);
  CHECK(again.frames() == 2);

  // A fan: the root with 1023 children.
  const Clip fan = silk::parse_bvh(with_motion(hierarchy(1024, false), 3 + 3 * 1024, 2), "fan.bvh");
  CHECK(fan.skeleton.size() == 1024);
  CHECK(fan.skeleton.joints[1023].parent == 0);
  CHECK(silk::parse_bvh(silk::write_bvh(fan), "again.bvh").skeleton.size() == 1024);
}

TEST_CASE("with the joint limit raised, a chain of 100000 joints reads and runs FK") {
  // Recursion over the hierarchy would exhaust the stack long before this depth.
  silk::BvhReadOptions options;
  options.max_joints = 100000;
  const std::string text = with_motion(hierarchy(100000, true, false), 6, 1);
  const Clip clip = silk::parse_bvh(text, "deep.bvh", options);
  REQUIRE(clip.skeleton.size() == 100000);
  const silk::Poses global = silk::forward_kinematics(clip.skeleton, clip.local);
  // 99999 bones of length 1, all along the root's turned +Y.
  CHECK(glm::length(global.position(0, 99999) - global.position(0, 0)) == Approx(99999.0));
  CHECK_THAT(parse_error(text), Catch::Contains("expected at most 1024 joints"));
}

// --- NaN and infinity ----------------------------------------------------------------------

TEST_CASE("NaN and infinity are refused wherever they are, with their line") {
  for (const char* bad_value : {"nan", "NaN", "-nan", "nan(123)", "inf", "-inf", "+inf", "Infinity",
                                "1e999", "-1e400", "1.8e308"}) {
    const std::string bad = bad_value;
    INFO(bad);
    const std::string finite_number = "expected a finite number";
    CHECK_THAT(parse_error(two_joints("2", 2, "0 " + bad + " 0")),
               Catch::StartsWith("test.bvh:8: ") && Catch::Contains(finite_number + " for OFFSET of JOINT Spine"));
    std::string text = two_joints();
    text.replace(text.find("0.033333"), 8, bad);
    CHECK_THAT(parse_error(text), Catch::StartsWith("test.bvh:18: ") && Catch::Contains(finite_number + " for Frame Time:"));
    text = two_joints();
    text.replace(text.rfind(" 5 0 0"), 2, " " + bad);  // frame 2, channel 7 (Spine Zrotation)
    CHECK_THAT(parse_error(text), Catch::StartsWith("test.bvh:20: ") &&
                                      Catch::Contains(finite_number + " for channel 7 (Spine Zrotation) of frame 2"));
  }
  // The largest finite numbers are not infinite.
  CHECK(parse_error(two_joints("2", 2, "0 1.7976931348623157e308 -1.7976931348623157e308")).empty());
  CHECK(parse_error(two_joints("2", 2, "0 4.9e-324 0")).empty());
}

TEST_CASE("a clip holding NaN or infinity is refused by the writer, naming frame and joint") {
  Clip clip = small_clip(3, 1.0);
  clip.local.position(2, 0).x = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(silk::write_bvh(clip), Catch::Contains("finite position at frame 3 of Hips"));
  clip = small_clip(3, 1.0);
  clip.local.rotation(1, 1).y = std::nan("");
  CHECK_THROWS_WITH(silk::write_bvh(clip), Catch::Contains("non-zero rotation at frame 2 of Spine"));
  clip = small_clip(3, 1.0);
  clip.local.rotation(0, 1) = dquat(0.0, 0.0, 0.0, 0.0);
  CHECK_THROWS_WITH(silk::write_bvh(clip), Catch::Contains("non-zero rotation at frame 1 of Spine"));
  clip = small_clip(3, 1.0);
  clip.frame_time = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(silk::write_bvh(clip), Catch::Contains("expected a frame time from 1e-05 to 3600 s, found inf"));
  clip.frame_time = 1e-300;
  CHECK_THROWS_WITH(silk::write_bvh(clip), Catch::Contains("found 1e-300"));
}

// --- Zero-length bones and degenerate rotations --------------------------------------------

TEST_CASE("zero-length bones: FK puts the child on its parent, IK inverts it") {
  const Clip clip = silk::parse_bvh(two_joints("2", 2, "0 0 0"), "zero.bvh");
  const silk::Poses global = silk::forward_kinematics(clip.skeleton, clip.local);
  for (int f = 0; f < 2; ++f) {
    CHECK(glm::length(global.position(f, 1) - global.position(f, 0)) == 0.0);
    CHECK(finite(global.rotation(f, 1)));
  }
  const silk::Poses local = silk::global_to_local(clip.skeleton, global);
  for (int f = 0; f < 2; ++f) {
    CHECK(glm::length(local.position(f, 1)) == 0.0);
    CHECK(quat_distance(local.rotation(f, 1), clip.local.rotation(f, 1)) < 1e-12);
  }
  // Every bone of zero length: no facing can be guessed, and the profile says so.
  std::string legs = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                     "JOINT LeftUpLeg\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\n"
                     "JOINT RightUpLeg\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\n}\n";
  const Clip flat = silk::parse_bvh(with_motion(legs, 12, 1), "flat.bvh");
  CHECK_THROWS_WITH(silk::match_profile(flat.skeleton), Catch::Contains("coincide in the rest pose"));
}

TEST_CASE("Euler angles and quaternions never turn finite input into NaN") {
  const double extremes[] = {0.0, -0.0, 4.9e-324, -1e-300, 1e-8, 89.99999999, 90.0, -90.0, 180.0, -180.0,
                             360.0, 1e6, 1e15, 1e300, -1e300, DBL_MAX, -DBL_MAX};
  for (const auto& order : kOrders)
    for (double a : extremes)
      for (double b : extremes)
        for (double c : {0.0, 45.0, DBL_MAX}) {
          const dvec3 angles(a, b, c);
          const dquat q = silk::euler_to_quat(angles, order);
          INFO(a << " " << b << " " << c);
          REQUIRE(finite(q));
          CHECK(is_unit(q));
          const dmat3 m = silk::euler_to_mat(angles, order);
          REQUIRE(finite(m));
          const dvec3 back = silk::quat_to_euler(q, order);
          REQUIRE(finite(back));
          CHECK(finite(silk::mat_to_euler(m, order)));
          CHECK(quat_distance(silk::euler_to_quat(back, order), q) < 1e-7);
        }

  // Quaternions of any finite length, zero included: the rotation of their direction.
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 200; ++i) {
    const dquat u = glm::normalize(dquat(normal(rng), normal(rng), normal(rng), normal(rng)));
    const dmat3 want = silk::quat_to_mat(u);
    for (double scale : {1e-300, 1e-170, 1e-10, 1.0, 1e10, 1e170, 1e300}) {
      INFO("scale " << scale);
      const dquat q = u * scale;
      CHECK(mat_distance(silk::quat_to_mat(q), want) < 1e-12);
      for (const auto& order : kOrders) CHECK(finite(silk::quat_to_euler(q, order)));
      CHECK(quat_distance(silk::mat_to_quat(silk::quat_to_mat(q)), u) < 1e-12);
    }
  }
  const dquat zero(0.0, 0.0, 0.0, 0.0);
  CHECK(mat_distance(silk::quat_to_mat(zero), dmat3(1.0)) == 0.0);
  CHECK(silk::quat_to_euler(zero, kOrders[0]) == dvec3(0.0));
  const dquat denormal(0.0, 4.9e-324, 0.0, 0.0);  // 180 degrees about X
  CHECK(mat_distance(silk::quat_to_mat(denormal), silk::euler_to_mat(dvec3(180.0, 0.0, 0.0), kOrders[0])) < 1e-12);
}

TEST_CASE("slerp_shorter_arc: a zero quaternion is the identity, any scale is its direction") {
  const dquat id(1.0, 0.0, 0.0, 0.0), zero(0.0, 0.0, 0.0, 0.0);
  const dquat x90 = silk::axis_quat(Axis::X, 90.0);
  for (double t : {0.0, 0.25, 0.5, 1.0}) {
    INFO(t);
    CHECK(quat_distance(silk::slerp_shorter_arc(zero, zero, t), id) == 0.0);
    CHECK(quat_distance(silk::slerp_shorter_arc(zero, x90, t), silk::slerp_shorter_arc(id, x90, t)) < 1e-15);
    CHECK(quat_distance(silk::slerp_shorter_arc(x90, zero, t), silk::slerp_shorter_arc(x90, id, t)) < 1e-15);
    for (double scale : {1e-300, 1e-170, 1e170, 1e300}) {
      INFO(scale);
      const dquat got = silk::slerp_shorter_arc(id * scale, x90 * scale, t);
      CHECK(is_unit(got));
      CHECK(quat_distance(got, silk::slerp_shorter_arc(id, x90, t)) < 1e-12);
    }
  }
}

TEST_CASE("make_continuous: a zero quaternion neither breaks the sign chain nor takes a sign") {
  const dquat q = silk::axis_quat(Axis::Y, 30.0), zero(0.0, 0.0, 0.0, 0.0);
  std::vector<dquat> chain = {q, zero, -q, -q, q};
  silk::make_continuous(chain.data(), 5, 1);
  CHECK(chain[1] == zero);
  for (int i : {0, 2, 3, 4}) CHECK(glm::dot(chain[static_cast<std::size_t>(i)], q) > 0.0);

  // A zero reference: the chain starts at the first quaternion with a sign.
  chain = {zero, -q, q, q};
  silk::make_continuous(chain.data(), 4, 1, zero);
  CHECK(chain[1] == -q);
  CHECK(chain[2] == -q);
  CHECK(chain[3] == -q);

  // NaN passes through without breaking the chain behind it.
  chain = {q, dquat(std::nan(""), 0.0, 0.0, 0.0), -q};
  silk::make_continuous(chain.data(), 3, 1);
  CHECK(glm::dot(chain[2], q) > 0.0);
}

TEST_CASE("mat_from_6d: degenerate input gives the identity, any finite scale a rotation") {
  const double zeros[6] = {0, 0, 0, 0, 0, 0};
  CHECK(silk::mat_from_6d(zeros) == dmat3(1.0));
  const double parallel[6] = {1, 2, 0, 0, 0, 0};  // both columns along X
  CHECK(silk::mat_from_6d(parallel) == dmat3(1.0));
  const double nan[6] = {std::nan(""), 0, 0, 1, 0, 0};
  CHECK(silk::mat_from_6d(nan) == dmat3(1.0));
  const double half_nan[6] = {1, std::nan(""), 0, 1, 0, 0};
  CHECK(silk::mat_from_6d(half_nan) == dmat3(1.0));

  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 200; ++i) {
    double six[6];
    for (double& v : six) v = normal(rng);
    const dmat3 want = silk::mat_from_6d(six);
    REQUIRE(is_rotation(want));
    for (double scale : {1e-10, 1e10, 1e160, 1e300, DBL_MAX / 4}) {
      double scaled[6];
      for (int k = 0; k < 6; ++k) scaled[k] = six[k] * scale;
      INFO("scale " << scale);
      const dmat3 got = silk::mat_from_6d(scaled);
      CHECK(is_rotation(got));
      CHECK(mat_distance(got, want) < 1e-12);
    }
  }
}

// --- write_bvh_file never loses a file ------------------------------------------------------

TEST_CASE("write_bvh_file without overwrite never replaces what is there") {
  const silk::test::TempFolder dir("silk-test-limits");
  const Clip clip = small_clip(2, 1.0);
  const std::string target = dir.file("out.bvh");
  {
    std::ofstream(target) << "someone else's";
  }
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, target), Catch::Contains(target) && Catch::Contains("exists"));
  CHECK(silk::test::read_text(target) == "someone else's");

  // A dangling symbolic link and a folder are there too.
  fs::create_symlink(dir.file("nowhere"), dir.file("link.bvh"));
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, dir.file("link.bvh")), Catch::Contains("exists"));
  CHECK(fs::is_symlink(dir.file("link.bvh")));
  fs::create_directory(dir.file("folder.bvh"));
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, dir.file("folder.bvh")), Catch::Contains("exists"));
  CHECK(dir.entries() == std::vector<std::string>{"folder.bvh", "link.bvh", "out.bvh"});

  silk::write_bvh_file(clip, target, true);
  CHECK(silk::test::read_text(target) == silk::write_bvh(clip));
  silk::write_bvh_file(clip, dir.file("new.bvh"));
  CHECK(silk::test::read_text(dir.file("new.bvh")) == silk::write_bvh(clip));
  CHECK(dir.entries() == std::vector<std::string>{"folder.bvh", "link.bvh", "new.bvh", "out.bvh"});
}

#if defined(__GLIBC__)
TEST_CASE("write_bvh_file: a file that appears after the check is not replaced") {
  // The race of a check-then-rename, made certain: the file appears just before
  // write_bvh_file gives the temporary file its name (see the seam at the top).
  const silk::test::TempFolder dir("silk-test-limits");
  const Clip clip = small_clip(50, 1.0);
  for (const Seam::Fail fail : {Seam::Fail::None, Seam::Fail::NoReplaceUnsupported, Seam::Fail::NoHardLinks}) {
    INFO("with the file system failing " << static_cast<int>(fail));
    const std::string target = dir.file("race" + std::to_string(static_cast<int>(fail)) + ".bvh");
    seam = {target, fail, false};
    CHECK_THROWS_WITH(silk::write_bvh_file(clip, target), Catch::Contains(target) && Catch::Contains("exists"));
    const bool appeared = seam.appeared;
    seam = {};
    CHECK(appeared);
    CHECK(silk::test::read_text(target) == "someone else's");

    // Without the other writer, each way creates the file.
    const std::string fresh = dir.file("fresh" + std::to_string(static_cast<int>(fail)) + ".bvh");
    seam = {"", fail, false};
    silk::write_bvh_file(clip, fresh);
    seam = {};
    CHECK(silk::test::read_text(fresh) == silk::write_bvh(clip));
  }
  CHECK(dir.entries().size() == 6u);  // no temporary file left behind

  // With overwrite, the other file is replaced, as asked.
  const std::string target = dir.file("race0.bvh");
  seam = {target, Seam::Fail::None, false};
  silk::write_bvh_file(clip, target, true);
  seam = {};
  CHECK(silk::test::read_text(target) == silk::write_bvh(clip));
}
#endif

TEST_CASE("write_bvh_file: of two writers racing for one new file, exactly one wins") {
  const silk::test::TempFolder dir("silk-test-limits");
  const Clip a = small_clip(50, 1.0), b = small_clip(50, 2.0);
  const std::string text_a = silk::write_bvh(a), text_b = silk::write_bvh(b);
  int double_wins = 0, lost = 0;
  for (int round = 0; round < 20; ++round) {
    const std::string target = dir.file("race" + std::to_string(round) + ".bvh");
    std::atomic<int> ready{0};
    std::atomic<bool> won_a{false}, won_b{false};
    auto writer = [&](const Clip& clip, std::atomic<bool>& won) {
      ++ready;
      while (ready < 2) {
      }
      try {
        silk::write_bvh_file(clip, target);
        won = true;
      } catch (const silk::Error&) {
      }
    };
    std::thread ta(writer, std::cref(a), std::ref(won_a)), tb(writer, std::cref(b), std::ref(won_b));
    ta.join();
    tb.join();
    const std::string text = fs::exists(target) ? silk::test::read_text(target) : "";
    double_wins += won_a && won_b;
    lost += (won_a && !won_b && text != text_a) || (won_b && !won_a && text != text_b) || (!won_a && !won_b);
  }
  CHECK(double_wins == 0);
  CHECK(lost == 0);
  CHECK(dir.entries().size() == 20u);  // no temporary file left behind
}

TEST_CASE("write_bvh_file: a failed write leaves neither a half-written file nor a changed one") {
  const silk::test::TempFolder dir("silk-test-limits");
  const Clip clip = small_clip(2000, 1.0);  // about 100 KB of text
  const std::string target = dir.file("out.bvh");
  {
    std::ofstream(target) << "the old file";
  }
  // The file system refuses to grow a file past 4 KB (as a full disk would refuse).
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit old_limit{};
  getrlimit(RLIMIT_FSIZE, &old_limit);
  rlimit small = old_limit;
  small.rlim_cur = 4096;
  REQUIRE(setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string new_error, replace_error;
  try {
    silk::write_bvh_file(clip, dir.file("new.bvh"));
  } catch (const silk::Error& e) {
    new_error = e.what();
  }
  try {
    silk::write_bvh_file(clip, target, true);
  } catch (const silk::Error& e) {
    replace_error = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  CHECK_THAT(new_error, Catch::Contains(dir.file("new.bvh")) && Catch::Contains("cannot write"));
  CHECK_THAT(replace_error, Catch::Contains(target) && Catch::Contains("cannot write"));
  CHECK(silk::test::read_text(target) == "the old file");
  CHECK(dir.entries() == std::vector<std::string>{"out.bvh"});
}
