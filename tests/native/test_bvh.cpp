// BVH reader and writer, and the Skeleton / Poses helpers.
//
// Values are checked against the file text through a second, deliberately naive reading
// (istringstream and std::stod, rotations from glm::angleAxis), so the reader and these
// tests never share a line of parsing or rotation code.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <sstream>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using silk::Axis;
using silk::Channel;
using silk::Clip;
using silk::dquat;
using silk::dvec3;
using silk::test::read_text;

namespace {

// What the file text says, read without the library.
struct TextFacts {
  std::vector<std::string> names;     // after ROOT and JOINT
  std::vector<std::string> channels;  // every CHANNELS name, in file order
  int end_sites = 0;
  int frames = -1;                    // the Frames: line
  std::string frame_time;
  int motion_lines = 0;               // non-blank lines after Frame Time
  std::vector<double> first, last;    // the first and last motion lines
};

std::vector<double> numbers(const std::string& line) {
  std::istringstream in(line);
  std::vector<double> out;
  for (std::string t; in >> t;) out.push_back(std::stod(t));
  return out;
}

TextFacts facts_of(const std::string& text) {
  TextFacts f;
  std::istringstream in(text);
  for (std::string t; in >> t && t != "MOTION";) {
    if (t == "ROOT" || t == "JOINT") {
      in >> t;
      f.names.push_back(t);
    } else if (t == "End") {
      ++f.end_sites;
    } else if (t == "CHANNELS") {
      int n = 0;
      in >> n;
      for (int i = 0; i < n && in >> t; ++i) f.channels.push_back(t);
    }
  }
  std::string t;
  in >> t >> f.frames >> t >> t >> f.frame_time;
  for (std::string line; std::getline(in, line);) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (f.motion_lines++ == 0) f.first = numbers(line);
    f.last = numbers(line);
  }
  return f;
}

std::vector<std::string> channel_names(const silk::Skeleton& s) {
  std::vector<std::string> out;
  for (const auto& j : s.joints)
    for (const Channel& c : j.channels)
      out.push_back(std::string(1, "XYZ"[static_cast<int>(c.axis)]) +
                    (c.kind == Channel::Kind::Position ? "position" : "rotation"));
  return out;
}

dvec3 unit(Axis a) {
  dvec3 v(0.0);
  v[static_cast<int>(a)] = 1.0;
  return v;
}

// Sign-agnostic: q and -q are the same rotation.
double quat_distance(const dquat& a, const dquat& b) {
  return std::min(glm::length(a - b), glm::length(a + b));
}

double max_abs(const dvec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

// Frame f of the clip against the numbers of its motion line.
void check_frame(const Clip& clip, int f, const std::vector<double>& values) {
  std::size_t i = 0;
  for (int j = 0; j < clip.skeleton.size(); ++j) {
    const silk::Joint& joint = clip.skeleton.joints[j];
    dvec3 position = joint.offset;
    dquat rotation(1.0, 0.0, 0.0, 0.0);
    for (const Channel& c : joint.channels) {
      REQUIRE(i < values.size());
      const double v = values[i++];
      if (c.kind == Channel::Kind::Position)
        position[static_cast<int>(c.axis)] = v;
      else
        rotation = rotation * glm::angleAxis(glm::radians(v), unit(c.axis));
    }
    INFO("frame " << f << ", joint " << joint.name);
    CHECK(max_abs(clip.local.position(f, j) - position) == 0.0);
    CHECK(quat_distance(clip.local.rotation(f, j), rotation) < 1e-12);
  }
  CHECK(i == values.size());
}

// The names, channels, frame count and the first and last frames against the text.
void check_against_text(const Clip& clip, const std::string& text) {
  const TextFacts f = facts_of(text);
  CHECK(clip.skeleton.names() == f.names);
  CHECK(channel_names(clip.skeleton) == f.channels);
  CHECK(std::count_if(clip.skeleton.joints.begin(), clip.skeleton.joints.end(),
                      [](const silk::Joint& j) { return j.has_end_site; }) == f.end_sites);
  CHECK(clip.frames() == f.frames);
  CHECK(f.motion_lines == f.frames);
  CHECK(clip.frame_time == std::stod(f.frame_time));
  REQUIRE(clip.frames() > 0);
  check_frame(clip, 0, f.first);
  check_frame(clip, clip.frames() - 1, f.last);
}

// "" when equal, else the first line that differs: a readable failure for long texts.
std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(sa, la));
    const bool more_b = static_cast<bool>(std::getline(sb, lb));
    if (!more_a && !more_b) return a == b ? "" : "same lines, different bytes";
    if (more_a != more_b || la != lb)
      return "line " + std::to_string(line) + ": '" + la.substr(0, 200) + "' vs '" + lb.substr(0, 200) + "'";
  }
}

// read -> write -> read keeps every number to print precision, and writing is a fixed point.
void check_round_trip(const Clip& clip) {
  const std::string text = silk::write_bvh(clip);
  const Clip again = silk::parse_bvh(text, "round-trip.bvh");
  REQUIRE(again.skeleton.names() == clip.skeleton.names());
  REQUIRE(again.skeleton.parents() == clip.skeleton.parents());
  REQUIRE(again.frames() == clip.frames());
  CHECK(again.frame_time == clip.frame_time);
  double offsets = 0.0, positions = 0.0, rotations = 0.0;
  for (int j = 0; j < clip.skeleton.size(); ++j) {
    const silk::Joint &a = clip.skeleton.joints[j], &b = again.skeleton.joints[j];
    CHECK(a.channels == b.channels);
    CHECK(a.has_end_site == b.has_end_site);
    offsets = std::max({offsets, max_abs(a.offset - b.offset), max_abs(a.end_site - b.end_site)});
    for (int f = 0; f < clip.frames(); ++f) {
      positions = std::max(positions, max_abs(clip.local.position(f, j) - again.local.position(f, j)));
      rotations = std::max(rotations, quat_distance(clip.local.rotation(f, j), again.local.rotation(f, j)));
    }
  }
  CHECK(offsets <= 5.000001e-7);  // half of the last printed decimal
  CHECK(positions <= 5.000001e-7);
  CHECK(rotations < 1e-6);
  CHECK(first_difference(silk::write_bvh(again), text) == "");
}

// The message of the silk::Error that parsing `text` throws, or "" when it parses.
std::string parse_error(const std::string& text, const std::string& name = "test.bvh",
                        const silk::BvhReadOptions& options = {}) {
  try {
    silk::parse_bvh(text, name, options);
  } catch (const silk::Error& e) {
    return e.what();
  }
  return "";
}

const std::vector<int> kLafanParents = {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9,
                                        10, 11, 12, 11, 14, 15, 16, 11, 18, 19, 20};

// A chain of `joints` joints, each the child of the one before, two frames.
std::string chain(int joints) {
  std::string s = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  for (int j = 1; j < joints; ++j)
    s += "JOINT j" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n";
  s += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int j = 0; j < joints; ++j) s += "}\n";
  s += "MOTION\nFrames: 2\nFrame Time: 0.033333\n";
  for (int f = 0; f < 2; ++f) {
    for (int v = 0; v < 3 + 3 * joints; ++v) s += std::to_string((f + 1) * (v % 7)) + " ";
    s += "\n";
  }
  return s;
}

}  // namespace

TEST_CASE("LaFAN1 excerpts: 22 joints, root XYZ position + ZYX rotation, ZYX elsewhere") {
  const auto files = silk::test::list_files(silk::test::shared_data("lafan1-excerpts"), ".bvh");
  REQUIRE(files.size() == 6);
  for (const std::string& path : files) {
    INFO(path);
    const std::string text = read_text(path);
    const Clip clip = silk::read_bvh_file(path);
    REQUIRE(clip.skeleton.size() == 22);
    CHECK(clip.skeleton.joints[0].name == "Hips");
    CHECK(clip.skeleton.parents() == kLafanParents);
    CHECK(clip.frame_time == 0.033333);
    const std::vector<Channel> root = {
        {Channel::Kind::Position, Axis::X}, {Channel::Kind::Position, Axis::Y},
        {Channel::Kind::Position, Axis::Z}, {Channel::Kind::Rotation, Axis::Z},
        {Channel::Kind::Rotation, Axis::Y}, {Channel::Kind::Rotation, Axis::X}};
    CHECK(clip.skeleton.joints[0].channels == root);
    for (int j = 1; j < 22; ++j)
      CHECK(clip.skeleton.joints[j].channels == std::vector<Channel>(root.begin() + 3, root.end()));
    check_against_text(clip, text);
    check_round_trip(clip);
  }

  // A few numbers straight from the text of run1_subject5.
  const Clip run = silk::read_bvh_file(silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh"));
  CHECK(run.frames() == 1800);
  CHECK(max_abs(run.skeleton.joints[1].offset - dvec3(0.103459, 1.857837, 10.548508)) == 0.0);
  CHECK(max_abs(run.local.position(0, 0) - dvec3(-212.453094, 92.805832, 428.178986)) == 0.0);
  CHECK(max_abs(run.local.position(0, 1) - dvec3(0.103459, 1.857837, 10.548508)) == 0.0);
  const dquat hips = glm::angleAxis(glm::radians(90.558951), dvec3(0, 0, 1)) *
                     glm::angleAxis(glm::radians(-1.372996), dvec3(0, 1, 0)) *
                     glm::angleAxis(glm::radians(91.128001), dvec3(1, 0, 0));
  CHECK(quat_distance(run.local.rotation(0, 0), hips) < 1e-12);
  CHECK(run.skeleton.joints[4].name == "LeftToe");
  CHECK(run.skeleton.joints[4].has_end_site);
  CHECK_FALSE(run.skeleton.joints[3].has_end_site);
}

TEST_CASE("CMU 131: 31 joints at 120 fps") {
  for (const char* name : {"131_01.bvh", "131_02.bvh", "131_03.bvh"}) {
    const std::string path = silk::test::shared_data(std::string("cmu/") + name);
    INFO(path);
    const Clip clip = silk::read_bvh_file(path);
    REQUIRE(clip.skeleton.size() == 31);
    CHECK(clip.skeleton.joints[0].name == "Hips");
    CHECK(clip.skeleton.joints[1].name == "LHipJoint");
    CHECK(clip.skeleton.joints[0].channels.size() == 6);
    CHECK(clip.frame_time == Approx(1.0 / 120.0).epsilon(1e-5));
    check_against_text(clip, read_text(path));
    check_round_trip(clip);
  }
}

TEST_CASE("Bandai Namco: 22 joints, 6 channels everywhere, order Z X Y") {
  const std::vector<Channel> layout = {
      {Channel::Kind::Position, Axis::X}, {Channel::Kind::Position, Axis::Y},
      {Channel::Kind::Position, Axis::Z}, {Channel::Kind::Rotation, Axis::Z},
      {Channel::Kind::Rotation, Axis::X}, {Channel::Kind::Rotation, Axis::Y}};
  for (int dataset : {1, 2}) {
    const std::string folder = silk::test::unpacked_data(
        "bandai/Bandai-Namco-Research-Motiondataset-" + std::to_string(dataset) + "/data");
    INFO(folder << " (unpack it with scripts/unpack-data)");
    REQUIRE(fs::is_directory(folder));
    const auto files = silk::test::list_files(folder, ".bvh");
    REQUIRE(files.size() > 100);
    const std::size_t step = dataset == 1 ? 10 : 100;  // a sample: every style and content
    for (std::size_t i = 0; i < files.size(); i += step) {
      INFO(files[i]);
      const Clip clip = silk::read_bvh_file(files[i]);
      REQUIRE(clip.skeleton.size() == 22);
      CHECK(clip.skeleton.joints[0].name == "joint_Root");
      CHECK(clip.skeleton.joints[1].name == "Hips");
      CHECK(clip.skeleton.joints[1].parent == 0);
      for (const auto& j : clip.skeleton.joints) CHECK(j.channels == layout);
      CHECK(clip.frame_time == 0.0333333);
      check_against_text(clip, read_text(files[i]));
      check_round_trip(clip);
    }
  }

  // Position channels replace the OFFSET: Spine's OFFSET is (15.7357, 0, 0), its frame-0
  // channels say (15.735700, 0.000005, -0.000001).
  const Clip clip = silk::read_bvh_file(silk::test::unpacked_data(
      "bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_raise-up-both-hands_active_001.bvh"));
  REQUIRE(clip.skeleton.joints[2].name == "Spine");
  CHECK(max_abs(clip.skeleton.joints[2].offset - dvec3(15.7357, 0.0, 0.0)) == 0.0);
  CHECK(max_abs(clip.local.position(0, 2) - dvec3(15.7357, 0.000005, -0.000001)) == 0.0);
}

TEST_CASE("tabs, CRLF, exponents, signs, an odd channel order, End Site, trailing blank lines") {
  const std::string text =
      "HIERARCHY\r\nROOT\tPelvis\r\n{\r\n  \tOFFSET 1.5e1 -2E-1 +3\r\n"
      "\tCHANNELS 6 Yrotation Xposition Zrotation Zposition Xrotation Yposition \r\n"
      "\tJOINT Arm\r\n\t{\r\n\t\tOFFSET .5 0 1e0\r\n\t\tCHANNELS 3 Xrotation Zrotation Yrotation\r\n"
      "\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 0 2.5\r\n\t\t}\r\n\t}\r\n"
      "\tJOINT Leg\r\n\t{\r\n\t\tOFFSET 0 -1 0\r\n\t\tCHANNELS 0\r\n\t}\r\n}\r\n"
      "MOTION\r\nFrames:\t2\r\nFrame Time:\t4.1666667e-2\r\n"
      "10\t1.5e1 -20 +2.5E-1 30   7 45 -1e1 .5\r\n"
      "0 0 0 0 0 0 0 0 -0\r\n\r\n \t\r\n\n";
  const Clip clip = silk::parse_bvh(text, "odd.bvh");
  REQUIRE(clip.skeleton.names() == std::vector<std::string>{"Pelvis", "Arm", "Leg"});
  CHECK(clip.skeleton.parents() == std::vector<int>{-1, 0, 0});
  CHECK(clip.frames() == 2);
  CHECK(clip.frame_time == 4.1666667e-2);
  CHECK(max_abs(clip.skeleton.joints[0].offset - dvec3(15, -0.2, 3)) == 0.0);
  CHECK(clip.skeleton.joints[1].has_end_site);
  CHECK(max_abs(clip.skeleton.joints[1].end_site - dvec3(0, 0, 2.5)) == 0.0);
  CHECK(clip.skeleton.joints[2].channels.empty());

  // Root: Yrotation 10, Xposition 15, Zrotation -20, Zposition 0.25, Xrotation 30, Yposition 7.
  CHECK(max_abs(clip.local.position(0, 0) - dvec3(15, 7, 0.25)) == 0.0);
  const auto R = [](double deg, double x, double y, double z) {
    return glm::angleAxis(glm::radians(deg), dvec3(x, y, z));
  };
  CHECK(quat_distance(clip.local.rotation(0, 0), R(10, 0, 1, 0) * R(-20, 0, 0, 1) * R(30, 1, 0, 0)) < 1e-12);
  // Arm, without position channels, sits at its OFFSET: Xrotation 45, Zrotation -10, Yrotation 0.5.
  CHECK(max_abs(clip.local.position(0, 1) - dvec3(0.5, 0, 1)) == 0.0);
  CHECK(quat_distance(clip.local.rotation(0, 1), R(45, 1, 0, 0) * R(-10, 0, 0, 1) * R(0.5, 0, 1, 0)) < 1e-12);
  // Leg has no channels at all.
  CHECK(max_abs(clip.local.position(1, 2) - dvec3(0, -1, 0)) == 0.0);
  CHECK(quat_distance(clip.local.rotation(1, 2), dquat(1, 0, 0, 0)) == 0.0);
  CHECK(max_abs(clip.local.position(1, 0)) == 0.0);

  const std::string written = silk::write_bvh(clip);
  CHECK(written.find("CHANNELS 6 Yrotation Xposition Zrotation Zposition Xrotation Yposition\n") != std::string::npos);
  CHECK(written.find("CHANNELS 0\n") != std::string::npos);
  CHECK(written.find("Frame Time: 0.041666667\n") != std::string::npos);
  check_round_trip(clip);
}

// 3ds Max's Biped writes names with spaces ("Bip01 L Thigh"); a name then runs to the end of
// its line, or to a brace on it.
TEST_CASE("joint names with spaces read to the end of their line, and write back") {
  const std::string text =
      "HIERARCHY\nROOT Bip01\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT Bip01 L  Thigh \t\n {\n  OFFSET 9 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT Bip01 L Calf {\n   OFFSET 0 -40 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   End Site\n   {\n    OFFSET 0 -40 0\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.0333333\n0 90 0 0 0 0 10 0 0 20 0 0\n";
  const Clip clip = silk::parse_bvh(text, "biped.bvh");
  CHECK(clip.skeleton.names() == std::vector<std::string>{"Bip01", "Bip01 L  Thigh", "Bip01 L Calf"});
  CHECK(clip.skeleton.parents() == std::vector<int>{-1, 0, 1});
  check_round_trip(clip);
  const std::string said = [&] {
    try {
      silk::parse_bvh("HIERARCHY\nROOT Bip01\n{\n OFFSET 0 0 0\n JOINT Bip01 Pelvis\n {\n OFFSET 0 0 0\n }\n"
                      " JOINT Bip01 Pelvis\n {\n OFFSET 0 0 0\n }\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "twice.bvh");
    } catch (const silk::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  CHECK_THAT(said, Catch::Contains("twice.bvh:9") && Catch::Contains("'Bip01 Pelvis' again (first at line 5)"));
  for (const char* bad : {"Bip01 L\nThigh", "Thigh ", " Thigh", "Thigh { x"}) {
    Clip written = clip;
    written.skeleton.joints[1].name = bad;
    CHECK_THROWS_WITH(silk::write_bvh(written), Catch::Contains("names that read back"));
  }
}

// MoDi's generated clips label their End Sites ("End Site #name: Head"); Blender and three.js
// read them. The label is skipped, on its line only: a brace missing below it is still refused.
TEST_CASE("words after End Site on its line are skipped") {
  const std::string head = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                           " JOINT Neck\n {\n  OFFSET 0 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                           "  End Site #name: Head\n";
  const std::string tail = "   OFFSET 0 9 2\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 90 0 0 0 0\n";
  const Clip clip = silk::parse_bvh(head + "  {\n" + tail, "modi.bvh");
  CHECK(clip.skeleton.names() == std::vector<std::string>{"Hips", "Neck"});
  CHECK(clip.skeleton.joints[1].has_end_site);
  CHECK(clip.skeleton.joints[1].end_site == dvec3(0, 9, 2));
  CHECK_THROWS_WITH(silk::parse_bvh(head + tail, "modi.bvh"), Catch::Contains("modi.bvh:11") && Catch::Contains("expected '{' after End Site of JOINT Neck, found 'OFFSET'"));
}

TEST_CASE("numbers read exactly as strtod reads them, short decimals and long ones alike") {
  // The reader has a fast path for plain decimals; every form must give strtod's double.
  std::mt19937_64 random(7);
  std::vector<std::string> values = {"0",        "-0",      ".5",       "-.25",     "7.",
                                     "123456789012345.6", "9007199254740993", "0.1234567890123456789",
                                     "1e-5",     "-2.5E+3", "000001.50", "4503599627370497.5"};
  for (int i = 0; i < 600; ++i) {
    const int digits = 1 + static_cast<int>(random() % 18);
    std::string v = (random() % 2) ? "-" : "";
    const int point = static_cast<int>(random() % (digits + 1));
    for (int d = 0; d < digits; ++d) {
      if (d == point) v += '.';
      v += static_cast<char>('0' + random() % 10);
    }
    values.push_back(v);
  }
  while (values.size() % 3) values.push_back("1");
  std::string text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\n";
  text += "Frames: " + std::to_string(values.size() / 3) + "\nFrame Time: 0.1\n";
  for (std::size_t i = 0; i < values.size(); i += 3)
    text += values[i] + " " + values[i + 1] + " " + values[i + 2] + "\n";
  const Clip clip = silk::parse_bvh(text, "numbers.bvh");
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double expected = std::strtod(values[i].c_str(), nullptr);
    const double got = clip.local.position(static_cast<int>(i / 3), 0)[static_cast<int>(i % 3)];
    INFO(values[i]);
    CHECK(got == expected);
    CHECK(std::signbit(got) == std::signbit(expected));
  }
}

TEST_CASE("a UTF-8 byte order mark and lower-case channel names are accepted") {
  const Clip clip = silk::parse_bvh(
      "\xEF\xBB\xBFHIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 zrotation xrotation yrotation\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3",  // and no newline at the end
      "bom.bvh");
  CHECK(clip.frames() == 1);
  CHECK(clip.skeleton.joints[0].channels[1] == Channel{Channel::Kind::Rotation, Axis::X});
}

TEST_CASE("motion lines beyond the Frames: count are frames too (fewer lines than it: frames_more_than_lines.bvh)") {
  // Some exporters count one frame short: assimp's test file Boxing_Toes.bvh says 3069 and
  // holds 3070. Every whole line is a frame, and writing over the text keeps its bytes.
  const std::string text =
      "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5 6\n7 8 9\n";
  const Clip clip = silk::parse_bvh(text, "short_count.bvh");
  REQUIRE(clip.frames() == 3);
  CHECK(clip.local.position(2, 0) == dvec3(7, 8, 9));
  CHECK(silk::write_bvh_over(text, clip, std::vector<bool>(3, false)) == text);
  Clip moved = clip;
  moved.local.position(2, 0) = dvec3(1, 1, 1);
  const std::string over = silk::write_bvh_over(text, moved, {false, false, true});
  const std::size_t kept = text.find("7 8 9");
  CHECK(over.substr(0, kept) == text.substr(0, kept));  // the header, its count included, and frames 1-2
  CHECK(silk::parse_bvh(over, "over.bvh").local.position(2, 0) == dvec3(1, 1, 1));
  // A line past the count must still be a whole motion line.
  CHECK_THAT(parse_error(text + "1 2\n", "short_count.bvh"),
             Catch::Contains("short_count.bvh:13:") && Catch::Contains("expected 3 values in frame 4, found 2"));
}

TEST_CASE("a chain of 1024 joints parses, 1025 are refused") {
  const Clip clip = silk::parse_bvh(chain(1024), "chain.bvh");
  REQUIRE(clip.skeleton.size() == 1024);
  for (int j = 0; j < 1024; ++j) CHECK(clip.skeleton.joints[j].parent == j - 1);
  CHECK(clip.skeleton.joints[1023].has_end_site);
  check_round_trip(clip);

  const std::string error = parse_error(chain(1025), "chain.bvh");
  CHECK_THAT(error, Catch::Contains("chain.bvh:") && Catch::Contains("expected at most 1024 joints"));

  silk::BvhReadOptions few;
  few.max_joints = 10;
  CHECK_THAT(parse_error(chain(11), "chain.bvh", few), Catch::Contains("expected at most 10 joints"));
  CHECK(parse_error(chain(10), "chain.bvh", few).empty());
}

TEST_CASE("a header claiming 10^9 frames is refused") {
  const std::string error = parse_error(read_text(silk::test::test_data("malformed/huge_frame_count.bvh")));
  CHECK_THAT(error, Catch::Contains("test.bvh:17:") && Catch::Contains("1000000000 frames"));

  std::string text = chain(2);
  const std::size_t at = text.find("Frames: 2");
  CHECK_THAT(parse_error(text.replace(at, 9, "Frames: 99999999999999999999")),
             Catch::Contains("expected a frame count"));
}

TEST_CASE("every malformed fixture is refused with its file, line and what was expected") {
  const std::string folder = silk::test::test_data("malformed");
  std::istringstream readme(read_text(folder + "/README.md"));
  std::vector<std::string> listed;
  for (std::string row; std::getline(readme, row);) {
    if (row.rfind("| `", 0) != 0) continue;
    // | `file` | line | `phrase` | why |
    std::vector<std::string> cells;
    std::istringstream cols(row.substr(1));
    for (std::string cell; std::getline(cols, cell, '|');) {
      cell.erase(0, cell.find_first_not_of(" `"));
      cell.erase(cell.find_last_not_of(" `") + 1);
      cells.push_back(cell);
    }
    REQUIRE(cells.size() >= 3);
    const std::string path = folder + "/" + cells[0];
    listed.push_back(path);
    INFO(row);
    std::string message;
    try {
      silk::read_bvh_file(path);
    } catch (const silk::Error& e) {
      message = e.what();
    }
    CHECK_THAT(message, Catch::StartsWith(path + ":" + cells[1] + ": ") && Catch::Contains(cells[2]));
  }
  std::sort(listed.begin(), listed.end());
  CHECK(listed == silk::test::list_files(folder, ".bvh"));
}

TEST_CASE("files larger than max_bytes are refused before they are read") {
  const std::string path = silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh");
  silk::BvhReadOptions small;
  small.max_bytes = 1000;
  try {
    silk::read_bvh_file(path, small);
    FAIL("no error");
  } catch (const silk::Error& e) {
    CHECK_THAT(e.what(), Catch::StartsWith(path + ": ") && Catch::Contains("max_bytes"));
  }
  CHECK_THAT(parse_error(read_text(path), "x.bvh", small), Catch::Contains("x.bvh: expected at most 1000 bytes"));
  CHECK_THROWS_WITH(silk::read_bvh_file("no/such/file.bvh"), Catch::Contains("no/such/file.bvh"));
}

TEST_CASE("written angles read back as the same rotation, near gimbal lock and at 180 too") {
  const silk::EulerOrder orders[] = {{Axis::X, Axis::Y, Axis::Z}, {Axis::X, Axis::Z, Axis::Y},
                                     {Axis::Y, Axis::X, Axis::Z}, {Axis::Y, Axis::Z, Axis::X},
                                     {Axis::Z, Axis::X, Axis::Y}, {Axis::Z, Axis::Y, Axis::X}};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-180.0, 180.0);
  for (const auto& order : orders) {
    Clip clip;
    silk::Joint joint;
    joint.name = "J";
    for (Axis a : order) joint.channels.push_back({Channel::Kind::Rotation, a});
    clip.skeleton.joints = {joint};
    std::vector<dvec3> angles;
    for (double middle : {90.0, -90.0})
      for (double delta : {0.0, 1e-9, 1e-7, 4e-7, 5e-7, 1e-6, 3e-6, 1e-5, 1e-3})
        for (double side : {0.0, 180.0, -180.0, 179.9999996, 37.25})
          angles.push_back({side, middle - std::copysign(delta, middle), -side / 3.0});
    std::uniform_real_distribution<double> exponent(-10.0, -2.0);
    for (int i = 0; i < 2000; ++i) {
      angles.push_back({angle(rng), angle(rng) / 2.0, angle(rng)});
      const double near_lock = 90.0 - std::pow(10.0, exponent(rng));
      angles.push_back({angle(rng), i % 2 ? near_lock : -near_lock, angle(rng)});
    }
    clip.local = silk::Poses(static_cast<int>(angles.size()), 1);
    for (std::size_t f = 0; f < angles.size(); ++f) {
      clip.local.rotation(static_cast<int>(f), 0) = silk::euler_to_quat(angles[f], order);
      clip.local.position(static_cast<int>(f), 0) = joint.offset;
    }
    check_round_trip(clip);
  }
}

TEST_CASE("write_bvh refuses clips the reader could not take back") {
  Clip clip = silk::read_bvh_file(silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh"));
  {
    Clip bad = clip;
    bad.skeleton.joints[3].name = "Hips";
    CHECK_THROWS_WITH(silk::write_bvh(bad), Catch::Contains("distinct joint names"));
  }
  {
    Clip bad = clip;
    bad.skeleton.joints[4].channels.pop_back();
    CHECK_THROWS_WITH(silk::write_bvh(bad), Catch::Contains("JOINT LeftToe: expected 0, 3 or 6 channels"));
  }
  {
    Clip bad = clip;
    bad.skeleton.joints[6].parent = 3;  // RightLeg under LeftFoot, whose subtree is closed
    CHECK_THROWS_WITH(silk::write_bvh(bad), Catch::Contains("depth-first order"));
  }
  {
    Clip bad = clip;
    bad.local.position(3, 0).y = std::nan("");
    CHECK_THROWS_WITH(silk::write_bvh(bad), Catch::Contains("frame 4 of Hips"));
  }
  {
    Clip bad = clip;
    bad.local = bad.local.slice(0, 3);
    bad.local.joints = 21;
    CHECK_THROWS_WITH(silk::write_bvh(bad), Catch::Contains("expected poses of 22 joints"));
  }
}

TEST_CASE("write_bvh_file: through a temporary file, never over an existing one unless asked") {
  const silk::test::TempFolder dir("silk-test-bvh");
  Clip clip = silk::read_bvh_file(silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh"));
  const std::string target = (dir.path / "out.bvh").string();

  silk::write_bvh_file(clip, target);
  CHECK(read_text(target) == silk::write_bvh(clip));
  CHECK(dir.entries() == std::vector<std::string>{"out.bvh"});

  const std::string first = read_text(target);
  clip.frame_time = 0.05;
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, target), Catch::Contains(target) && Catch::Contains("overwrite"));
  CHECK(read_text(target) == first);

  silk::write_bvh_file(clip, target, true);
  CHECK(read_text(target) == silk::write_bvh(clip));
  CHECK(silk::read_bvh_file(target).frame_time == 0.05);

  // Failures leave no temporary file behind.
  const std::string missing = (dir.path / "no" / "such" / "folder.bvh").string();
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, missing), Catch::Contains(missing));
  fs::create_directory(dir.path / "folder.bvh");
  const std::string folder = (dir.path / "folder.bvh").string();
  CHECK_THROWS_WITH(silk::write_bvh_file(clip, folder, true), Catch::Contains(folder));
  Clip bad = clip;
  bad.frame_time = 0.0;
  CHECK_THROWS_AS(silk::write_bvh_file(bad, (dir.path / "bad.bvh").string()), silk::Error);
  CHECK(dir.entries() == std::vector<std::string>{"folder.bvh", "out.bvh"});
}

TEST_CASE("Skeleton and Poses helpers") {
  const Clip clip = silk::read_bvh_file(silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh"));
  const silk::Skeleton& s = clip.skeleton;
  CHECK(s.find("Hips") == 0);
  CHECK(s.find("LeftToe") == 4);
  CHECK(s.find("Nobody") == -1);
  CHECK(s.names().size() == 22);
  CHECK(s.is_ancestor(0, 4));
  CHECK(s.is_ancestor(4, 4));
  CHECK(s.is_ancestor(1, 3));
  CHECK_FALSE(s.is_ancestor(4, 1));
  CHECK_FALSE(s.is_ancestor(1, 6));
  CHECK_FALSE(s.is_ancestor(0, 99));

  silk::Skeleton cycle = s;  // a broken parent table must not hang
  cycle.joints[0].parent = 4;
  CHECK_FALSE(cycle.is_ancestor(9, 4));

  const silk::Poses part = clip.local.slice(3, 4);
  CHECK(part.frames == 4);
  CHECK(part.joints == 22);
  CHECK(max_abs(part.position(0, 0) - clip.local.position(3, 0)) == 0.0);
  CHECK(quat_distance(part.rotation(3, 7), clip.local.rotation(6, 7)) == 0.0);
  CHECK(clip.local.slice(10, 0).frames == 0);
  CHECK_THROWS_AS(clip.local.slice(8, 3), silk::Error);
  CHECK_THROWS_AS(clip.local.slice(-1, 2), silk::Error);

  const silk::Poses fresh(2, 3);
  CHECK(fresh.rotations.size() == 6);
  CHECK(quat_distance(fresh.rotation(1, 2), dquat(1, 0, 0, 0)) == 0.0);
  CHECK_THROWS_AS(silk::Poses(-1, 3), silk::Error);
}

TEST_CASE("write_bvh_over keeps the source byte for byte except the frames it rewrites") {
  const std::string path = silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh");
  const std::string text = silk::test::read_text(path);
  silk::Clip clip = silk::parse_bvh(text, path);
  std::vector<bool> none(static_cast<std::size_t>(clip.frames()), false);
  CHECK(silk::write_bvh_over(text, clip, none) == text);

  // Change frame 4, rewrite it: only its line differs, and it is write_bvh's line for it.
  clip.local.rotation(4, 3) = silk::dquat(std::cos(0.3), 0, std::sin(0.3), 0);
  std::vector<bool> four = none;
  four[4] = true;
  const std::string over = silk::write_bvh_over(text, clip, four);
  auto lines = [](const std::string& t) {
    std::vector<std::string> v;
    std::stringstream ss(t);
    for (std::string l; std::getline(ss, l);) v.push_back(l);
    return v;
  };
  const auto a = lines(text), b = lines(over), fresh = lines(silk::write_bvh(clip));
  REQUIRE(a.size() == b.size());
  int differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differing += a[i] != b[i];
  CHECK(differing == 1);
  CHECK(b[b.size() - 10 + 4].substr(0, b[b.size() - 10 + 4].find_last_not_of('\r') + 1) == fresh[fresh.size() - 10 + 4]);
  const silk::Clip back = silk::parse_bvh(over, "over.bvh");
  CHECK(std::abs(std::abs(glm::dot(back.local.rotation(4, 3), clip.local.rotation(4, 3))) - 1) < 1e-9);

  // CRLF sources keep their line endings.
  std::string crlf;
  for (char c : text)
    if (c != '\r') crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const std::string over_crlf = silk::write_bvh_over(crlf, silk::parse_bvh(crlf, "crlf.bvh"), four);
  CHECK(over_crlf.find("\n") == over_crlf.find("\r\n") + 1);
  CHECK(std::count(over_crlf.begin(), over_crlf.end(), '\n') == std::count(over_crlf.begin(), over_crlf.end(), '\r'));

  // A byte order mark, which parse_bvh skips, is kept and does not stop the rewrite (found
  // by fuzz_inbetween: write_bvh_over refused the text parse_bvh had read the clip from).
  const std::string bom = "\xEF\xBB\xBF" + text;
  const std::string over_bom = silk::write_bvh_over(bom, clip, four);
  CHECK(over_bom == "\xEF\xBB\xBF" + over);

  // A clip that is not the source's is refused.
  CHECK_THROWS_AS(silk::write_bvh_over(text, clip, std::vector<bool>(3, false)), silk::Error);
  silk::Clip shorter = clip;
  shorter.local = clip.local.slice(0, 5);
  CHECK_THROWS_WITH(silk::write_bvh_over(text, shorter, std::vector<bool>(5, false)), Catch::Contains("frame count"));
}
