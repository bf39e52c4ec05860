// BVH reading and writing.
//
// The reader is a single pass over the text: the hierarchy is read token by token with an
// explicit stack of open joints (a chain of 1024 joints must not exhaust the call stack),
// the motion line by line straight into the clip's poses. Every refusal names the source,
// the line and what was expected there. Frames and channels in messages count from 1, as
// a person reading the file counts them.
#include "silk/bvh.hpp"

#include <algorithm>
#include <cerrno>
#include <cctype>
#include <charconv>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <new>
#include <set>
#include <unordered_map>

#include "common.hpp"
#include "silk/error.hpp"

// write_bvh_file's no-overwrite case needs an operation that fails when the name exists:
// renameat2(RENAME_NOREPLACE) on Linux, link() on POSIX systems (Emscripten's included).
#if defined(__unix__) || defined(__APPLE__)
#include <fcntl.h>
#include <unistd.h>
#define SILK_POSIX_FILES 1
#if defined(__linux__) && defined(__GLIBC__) && defined(RENAME_NOREPLACE)
#define SILK_HAVE_RENAMEAT2 1
#endif
#else
#define SILK_POSIX_FILES 0
#endif

namespace silk {
namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

// A token as it appears in a message: quoted, cut short, control bytes made visible.
std::string quoted(std::string_view token) {
  if (token.empty()) return "end of file";
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < std::min(token.size(), kMax); ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  }
  return out + (token.size() > kMax ? "...'" : "'");
}

enum class Number { Ok, NotANumber, NotFinite };

// Motion lines are mostly short plain decimals ("-12.345678"). For those, Clinger's fast path
// is exact: when the digits form an integer m ≤ 2^53 and there are k ≤ 22 of them after the
// point, m and 10^k are both exact doubles and one IEEE division rounds m / 10^k correctly,
// which is what strtod returns. It matters in WebAssembly, whose libc has only a slow strtod.
bool parse_plain_decimal(const char* first, const char* last, double& out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                      1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const bool negative = first != last && *first == '-';
  const char* p = first + (negative ? 1 : 0);
  std::uint64_t m = 0;
  int digits = 0, after_point = -1;
  for (; p != last; ++p) {
    if (*p == '.' && after_point < 0) {
      after_point = 0;
      continue;
    }
    if (*p < '0' || *p > '9' || ++digits > 16) return false;
    m = m * 10 + static_cast<std::uint64_t>(*p - '0');
    if (after_point >= 0) ++after_point;
  }
  const int k = after_point < 0 ? 0 : after_point;
  if (digits == 0 || m > (std::uint64_t{1} << 53) || k > 22) return false;
  const double value = static_cast<double>(m) / kPow10[k];
  out = negative ? -value : value;
  return true;
}

// The whole of [first, last) (a token: no spaces) as a decimal number, as strtod reads it
// but without hex. Out-of-range values count as not finite.
Number parse_number(const char* first, const char* last, double& out) {
  if (first != last && *first == '+') ++first;  // from_chars refuses the sign strtod takes
  if (first == last || *first == '+') return Number::NotANumber;
  if (parse_plain_decimal(first, last, out)) return Number::Ok;
#if defined(__cpp_lib_to_chars)
  const auto [end, ec] = std::from_chars(first, last, out);
  if (end != last || (ec != std::errc() && ec != std::errc::result_out_of_range))
    return Number::NotANumber;
  if (ec == std::errc::result_out_of_range) return Number::NotFinite;
#else
  // Emscripten's libc++ lacks floating-point from_chars; strtod needs a terminated copy.
  char buf[64];
  const auto n = static_cast<std::size_t>(last - first);
  if (n >= sizeof buf || std::memchr(first, 'x', n) || std::memchr(first, 'X', n))
    return Number::NotANumber;
  std::memcpy(buf, first, n);
  buf[n] = '\0';
  char* end = nullptr;
  errno = 0;
  out = std::strtod(buf, &end);
  if (end != buf + n) return Number::NotANumber;
  if (errno == ERANGE) return Number::NotFinite;
#endif
  return std::isfinite(out) ? Number::Ok : Number::NotFinite;
}

constexpr const char* kChannelNames[2][3] = {{"Xposition", "Yposition", "Zposition"},
                                             {"Xrotation", "Yrotation", "Zrotation"}};

bool parse_channel(std::string_view token, Channel& out) {
  for (int kind = 0; kind < 2; ++kind)
    for (int axis = 0; axis < 3; ++axis) {
      const std::string_view name = kChannelNames[kind][axis];
      const bool same = token.size() == name.size() &&
                        std::equal(token.begin(), token.end(), name.begin(), [](char a, char b) {
                          return std::tolower(static_cast<unsigned char>(a)) ==
                                 std::tolower(static_cast<unsigned char>(b));
                        });
      if (same) {
        out = {kind ? Channel::Kind::Rotation : Channel::Kind::Position, static_cast<Axis>(axis)};
        return true;
      }
    }
  return false;
}

// Where a joint's channels sit among its values on a motion line.
struct Layout {
  int first = 0;                   // index of the joint's first value on the line
  int position[3] = {-1, -1, -1};  // per axis X, Y, Z
  int rotation[3] = {-1, -1, -1};  // in file order, the order of `order`
  EulerOrder order{};
  bool has_position() const { return position[0] >= 0; }
  bool has_rotation() const { return rotation[0] >= 0; }
};

// What is wrong with a joint's channels, or "" when a reader and the writer can use them:
// each kind at most once, positions all three or none, rotations all three or none.
std::string check_channels(const std::vector<Channel>& channels) {
  const std::size_t n = channels.size();
  if (n != 0 && n != 3 && n != 6)
    return "expected 0, 3 or 6 channels, found " + std::to_string(n);
  int positions = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < i; ++k)
      if (channels[k] == channels[i])
        return std::string("expected each channel at most once, found ") +
               channel_name(channels[i]) + " twice";
    positions += channels[i].kind == Channel::Kind::Position;
  }
  if (positions % 3 != 0)
    return "expected all three position channels or none, and all three rotation channels "
           "or none, found " + std::to_string(positions) + " position and " +
           std::to_string(n - static_cast<std::size_t>(positions)) + " rotation channels";
  return "";
}

Layout layout_of(const std::vector<Channel>& channels, int first) {
  Layout layout;
  layout.first = first;
  int r = 0;
  for (int i = 0; i < static_cast<int>(channels.size()); ++i) {
    const Channel& c = channels[static_cast<std::size_t>(i)];
    if (c.kind == Channel::Kind::Position) {
      layout.position[static_cast<int>(c.axis)] = i;
    } else {
      layout.order[static_cast<std::size_t>(r)] = c.axis;
      layout.rotation[r++] = i;
    }
  }
  return layout;
}

std::vector<Layout> layouts_of(const Skeleton& skeleton, int& values_per_frame) {
  std::vector<Layout> out;
  values_per_frame = 0;
  for (const Joint& j : skeleton.joints) {
    out.push_back(layout_of(j.channels, values_per_frame));
    values_per_frame += static_cast<int>(j.channels.size());
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Reading

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  // The next whitespace-separated token; empty at the end of the text.
  std::string_view next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) line_ += text_[pos_++] == '\n';
    if (pos_ == text_.size()) return {};
    token_line_ = line_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return last_ = text_.substr(start, pos_ - start);
  }

  // Whether another token follows on the current line (which a CR ends too).
  bool more_on_line() const {
    for (std::size_t p = pos_; p < text_.size(); ++p) {
      if (text_[p] == '\n' || text_[p] == '\r') return false;
      if (!is_space(text_[p])) return true;
    }
    return false;
  }

  std::string_view peek() {
    const std::size_t pos = pos_;
    const int line = line_, token_line = token_line_;
    const std::string_view last = last_, t = next();
    pos_ = pos, line_ = line, token_line_ = token_line, last_ = last;
    return t;
  }

  void expect(std::string_view want, const std::string& where) {
    const std::string_view t = next();
    if (t != want) fail("expected '" + std::string(want) + "' " + where + ", found " + quoted(t));
  }

  double number(const std::string& what) {
    const std::string_view t = next();
    double v = 0.0;
    const Number n = parse_number(t.data(), t.data() + t.size(), v);
    if (n == Number::NotANumber) fail("expected a number for " + what + ", found " + quoted(t));
    if (n == Number::NotFinite)
      fail("expected a finite number for " + what + ", found " + quoted(t));
    return v;
  }

  // Errors point at the last token read: at the end of the text, the last line with text.
  [[noreturn]] void fail(const std::string& what) const { fail_at(token_line_, what); }
  [[noreturn]] void fail_at(int line, const std::string& what) const {
    // Joint names can hold any byte but white space; a message shows control bytes as '?',
    // as quoted() does, so that a NUL in a name cannot cut it short.
    std::string said = what;
    std::replace_if(said.begin(), said.end(), [](char c) {
      const auto u = static_cast<unsigned char>(c);
      return u < 0x20 || u == 0x7f;
    }, '?');
    throw Error(source_ + ":" + std::to_string(line) + ": " + said);
  }

  int line() const { return token_line_; }
  std::string_view last() const { return last_; }
  std::string_view text() const { return text_; }
  std::size_t pos() const { return pos_; }

 private:
  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int token_line_ = 1;
  std::string_view last_;
};

std::string joint_label(const Joint& j) { return (j.parent < 0 ? "ROOT " : "JOINT ") + j.name; }

// OFFSET x y z
dvec3 read_offset(Parser& in, const std::string& owner) {
  in.expect("OFFSET", "after '{' of " + owner);
  dvec3 v;
  for (int a = 0; a < 3; ++a) v[a] = in.number("OFFSET of " + owner);
  return v;
}

// CHANNELS n name...
std::vector<Channel> read_channels(Parser& in, const std::string& owner) {
  in.next();  // CHANNELS itself
  const int line = in.line();
  const std::string_view count_token = in.next();
  int count = -1;
  const char* end = count_token.data() + count_token.size();
  if (std::from_chars(count_token.data(), end, count).ptr != end ||
      (count != 0 && count != 3 && count != 6))
    in.fail("expected a channel count of 0, 3 or 6 after CHANNELS of " + owner + ", found " +
            quoted(count_token));
  std::vector<Channel> channels(static_cast<std::size_t>(count));
  for (Channel& c : channels) {
    const std::string_view t = in.next();
    if (!parse_channel(t, c))
      in.fail("expected a channel name (Xposition, Yposition, Zposition, Xrotation, Yrotation "
              "or Zrotation) in CHANNELS of " + owner + ", found " + quoted(t));
  }
  const std::string problem = check_channels(channels);
  if (!problem.empty()) in.fail_at(line, owner + ": " + problem);
  return channels;
}

void read_hierarchy(Parser& in, Skeleton& skeleton, int max_joints) {
  in.expect("HIERARCHY", "at the start of the file");
  in.expect("ROOT", "after HIERARCHY");

  std::unordered_map<std::string_view, int> declared;  // joint name -> its line
  std::vector<std::pair<int, int>> open;               // (joint, line of its name) until '}'

  auto open_joint = [&](int parent) {
    std::string_view name = in.next();
    const char* keyword = parent < 0 ? "ROOT" : "JOINT";
    if (name.empty() || name == "{" || name == "}")
      in.fail(std::string("expected a joint name after ") + keyword + ", found " + quoted(name));
    // A name may hold spaces (3ds Max's "Bip01 L Thigh"): the rest of its line, up to a brace.
    while (in.more_on_line() && in.peek() != "{") {
      const std::string_view more = in.next();
      name = std::string_view(name.data(), static_cast<std::size_t>(more.data() + more.size() - name.data()));
    }
    if (const auto it = declared.find(name); it != declared.end())
      in.fail("expected a new joint name, found " + quoted(name) + " again (first at line " +
              std::to_string(it->second) + ")");
    if (skeleton.size() >= max_joints)
      in.fail("expected at most " + std::to_string(max_joints) +
              " joints (BvhReadOptions::max_joints), found more at " + keyword + " " +
              std::string(name));
    declared.emplace(name, in.line());
    open.emplace_back(skeleton.size(), in.line());

    Joint joint;
    joint.name = std::string(name);
    joint.parent = parent;
    const std::string owner = joint_label(joint);
    in.expect("{", "after " + owner);
    joint.offset = read_offset(in, owner);
    if (in.peek() == "CHANNELS") joint.channels = read_channels(in, owner);
    skeleton.joints.push_back(std::move(joint));
  };

  open_joint(-1);
  while (!open.empty()) {
    const int current = open.back().first;
    // Built only when needed: copying the name at every token would cost a joint's name
    // length once per child, quadratic for a long-named root with many children.
    const auto owner = [&] { return joint_label(skeleton.joints[static_cast<std::size_t>(current)]); };
    const std::string_view t = in.next();
    if (t == "JOINT") {
      open_joint(current);
    } else if (t == "End") {
      Joint& joint = skeleton.joints[static_cast<std::size_t>(current)];
      if (joint.has_end_site) in.fail("expected at most one End Site in " + owner());
      const std::string label = owner();  // once per joint: End Site comes at most once
      in.expect("Site", "after End in " + label);
      // Some writers label the End Site on its line (MoDi's "End Site #name: Head"); Blender's
      // and three.js's readers skip the rest of that line, and so does this one.
      while (in.more_on_line() && in.peek() != "{") in.next();
      in.expect("{", "after End Site of " + label);
      joint.end_site = read_offset(in, "End Site of " + label);
      joint.has_end_site = true;
      in.expect("}", "to close End Site of " + label);
    } else if (t == "}") {
      open.pop_back();
    } else if (t.empty()) {
      in.fail("expected '}' to close " + owner() + " (opened at line " +
              std::to_string(open.back().second) + "), found end of file");
    } else {
      in.fail("expected JOINT, End Site or '}' in " + owner() + ", found " + quoted(t));
    }
  }
}

struct MotionHeader {
  long long frames = 0;
  int frames_line = 0;
  double frame_time = 0.0;
};

MotionHeader read_motion_header(Parser& in) {
  const std::string_view t = in.next();
  if (t != "MOTION")
    in.fail("expected MOTION after the hierarchy, found " + quoted(t) +
            (t == "}" ? " (one '}' too many)" : ""));
  MotionHeader h;
  in.expect("Frames:", "after MOTION");
  const std::string_view count = in.next();
  h.frames_line = in.line();
  const char* end = count.data() + count.size();
  const auto [stop, ec] = std::from_chars(count.data(), end, h.frames);
  if (count.empty() || stop != end || ec != std::errc() || h.frames < 0)
    in.fail("expected a frame count (a whole number, 0 or more) after Frames:, found " +
            quoted(count));
  in.expect("Frame", "after the Frames: line");
  in.expect("Time:", "after Frame");
  h.frame_time = in.number("Frame Time:");
  if (!usable_frame_time(h.frame_time))
    in.fail("expected a Frame Time: " + frame_time_range() + ", found " + quoted(in.last()));
  return h;
}

int count_tokens(const char* p, const char* end) {
  int n = 0;
  for (; p < end; ++p) n += !is_space(*p) && (p + 1 == end || is_space(p[1]));
  return n;
}

// "Hips Zrotation": the channel behind a value of a motion line, for the person fixing it.
std::string channel_label(const Skeleton& skeleton, int value) {
  for (const Joint& joint : skeleton.joints) {
    const int n = static_cast<int>(joint.channels.size());
    if (value < n) return joint.name + " " + channel_name(joint.channels[static_cast<std::size_t>(value)]);
    value -= n;
  }
  return "?";
}

// The values of one motion line into `out`; returns 0 for a blank line.
int read_motion_line(const Parser& in, const char* begin, const char* eol, double* out, int count,
                     int frame, int line, const Skeleton& skeleton) {
  const auto wrong_count = [&](int found) {
    in.fail_at(line, "expected " + std::to_string(count) + " values in frame " +
                         std::to_string(frame + 1) + ", found " + std::to_string(found));
  };
  int n = 0;
  for (const char* p = begin;;) {
    while (p < eol && is_space(*p)) ++p;
    if (p == eol) break;
    const char* token = p;
    while (p < eol && !is_space(*p)) ++p;
    if (n == count) wrong_count(count_tokens(begin, eol));
    const Number kind = parse_number(token, p, out[n]);
    if (kind != Number::Ok)
      in.fail_at(line, std::string(kind == Number::NotFinite ? "expected a finite number"
                                                             : "expected a number") +
                           " for channel " + std::to_string(n + 1) + " (" +
                           channel_label(skeleton, n) + ") of frame " + std::to_string(frame + 1) +
                           ", found " + quoted(std::string_view(token, static_cast<std::size_t>(p - token))));
    ++n;
  }
  if (n != 0 && n != count) wrong_count(n);
  return n;
}

// The lines of [p, end) with something other than white space: the motion lines there are.
long long count_nonblank_lines(const char* p, const char* const end) {
  long long n = 0;
  while (p < end) {
    const auto* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    const char* const eol = nl ? nl : end;
    n += std::find_if_not(p, eol, is_space) != eol;
    p = nl ? nl + 1 : end;
  }
  return n;
}

std::string motion_lines(int n) { return std::to_string(n) + (n == 1 ? " motion line" : " motion lines"); }

void read_motion(Parser& in, Clip& clip, std::size_t max_poses) {
  const MotionHeader h = read_motion_header(in);
  clip.frame_time = h.frame_time;

  // The motion starts on the line after Frame Time.
  const std::string_view text = in.text();
  std::size_t pos = in.pos();
  while (pos < text.size() && text[pos] != '\n') {
    if (!is_space(text[pos]))
      in.fail("expected the end of the line after Frame Time:, found " +
              quoted(text.substr(pos, text.find_first_of(" \t\r\n", pos) - pos)));
    ++pos;
  }
  int line = in.line() + 1;
  pos = std::min(pos + 1, text.size());

  const Skeleton& skeleton = clip.skeleton;
  int count = 0;
  const std::vector<Layout> layouts = layouts_of(skeleton, count);
  if (count == 0) in.fail_at(h.frames_line, "expected CHANNELS on at least one joint, found none");

  // Frames: is only a claim. Each value takes at least one digit and one separator, so the
  // rest of the text bounds the frame count before anything is allocated for it.
  const long long room = static_cast<long long>((text.size() - pos + 1) / (2 * static_cast<std::size_t>(count)));
  if (h.frames > room || h.frames > INT_MAX)
    in.fail_at(h.frames_line, "expected Frames: to count the motion lines, found " +
                                  std::to_string(h.frames) + " frames of " + std::to_string(count) +
                                  " values, more than the " + std::to_string(text.size() - pos) +
                                  " bytes that follow can hold");
  const int frames = static_cast<int>(h.frames);
  // Joints without channels take no text on a motion line, so the bound above leaves the
  // poses (56 bytes per frame and joint) unbounded by the text: they have a limit of their own.
  const auto joints = static_cast<unsigned long long>(skeleton.size());
  if (static_cast<unsigned long long>(frames) * joints > max_poses)
    in.fail_at(h.frames_line, "expected at most " + std::to_string(max_poses) +
                                  " poses (frames x joints, BvhReadOptions::max_poses), found Frames: " +
                                  std::to_string(frames) + " of " + std::to_string(joints) + " joints, " +
                                  std::to_string(static_cast<unsigned long long>(frames) * joints) + " poses");
  // The poses are allocated for the non-blank lines that are there, not for the claim, which
  // lines of white space alone can make pass the bound above (at 56 bytes per joint and
  // frame, joints without channels included). A claim the lines do not meet fails below.
  // Lines beyond the claim are frames too, as Blender reads them: some exporters count one
  // frame short (assimp's own test file Boxing_Toes.bvh says 3069 and holds 3070), and
  // reading every line loses nothing; each must still be a whole motion line.
  const long long lines = count_nonblank_lines(text.data() + pos, text.data() + text.size());
  if (lines > frames && static_cast<unsigned long long>(lines) * joints > max_poses)
    in.fail_at(h.frames_line, "expected at most " + std::to_string(max_poses) +
                                  " poses (frames x joints, BvhReadOptions::max_poses), found " +
                                  std::to_string(lines) + " motion lines of " + std::to_string(joints) + " joints");
  const int held = static_cast<int>(std::min<long long>(lines, INT_MAX));
  try {
    clip.local = Poses(held, skeleton.size());
  } catch (const std::bad_alloc&) {
    in.fail_at(h.frames_line, "cannot hold " + std::to_string(held) +
                                  " frames of " + std::to_string(skeleton.size()) +
                                  " joints in memory");
  }

  std::vector<double> values(static_cast<std::size_t>(count));
  const char* p = text.data() + pos;
  const char* const end = text.data() + text.size();
  int f = 0;
  for (; p < end; ++line) {
    const auto* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    const char* eol = nl ? nl : end;
    if (read_motion_line(in, p, eol, values.data(), count, f, line, skeleton) != 0) {
      for (int j = 0; j < skeleton.size(); ++j) {
        const Layout& l = layouts[static_cast<std::size_t>(j)];
        const double* v = values.data() + l.first;
        dvec3& position = clip.local.position(f, j);
        position = skeleton.joints[static_cast<std::size_t>(j)].offset;
        if (l.has_position())
          position = dvec3(v[l.position[0]], v[l.position[1]], v[l.position[2]]);
        if (l.has_rotation())
          clip.local.rotation(f, j) =
              euler_to_quat(dvec3(v[l.rotation[0]], v[l.rotation[1]], v[l.rotation[2]]), l.order);
      }
      ++f;
    }
    p = nl ? nl + 1 : end;
  }
  if (f < frames)
    in.fail_at(h.frames_line, "expected " + motion_lines(frames) + " as Frames: says, found " +
                                  std::to_string(f));
}

// ---------------------------------------------------------------------------------------
// Writing

// "%.6f", with the sign of a zero dropped: -0.0000001 and its re-read 0 print alike.
void put_fixed(std::string& out, double v) {
  char buf[352];  // %.6f of the largest double is 316 characters
  const int n = std::snprintf(buf, sizeof buf, "%.6f", v);
  const bool negative_zero = std::strcmp(buf, "-0.000000") == 0;
  out.append(buf + negative_zero, static_cast<std::size_t>(n - negative_zero));
}

// An angle as a reader of the written file will see it: rounded to 6 decimals, and 180
// rather than -180 (the range of quat_to_euler is (-180, 180]). k / 1e6 is the double
// nearest to the decimal k·10⁻⁶ (IEEE division rounds correctly), which is what reading the
// printed k back gives; only at exact ties may the k chosen differ from printf's.
double as_printed(double degrees) {
  const double rounded = std::round(degrees * 1e6) / 1e6;
  return rounded <= -180.0 ? rounded + 360.0 : rounded;
}

dvec3 as_printed(const dvec3& v) { return {as_printed(v.x), as_printed(v.y), as_printed(v.z)}; }

// Within this many degrees of ±90 the middle angle is written as exactly ±90. Closer to
// gimbal lock than this, the rounding noise of the first and last angles (divided by cos b)
// outgrows the printed precision, and no rounding of them need read back to itself; at
// exactly ±90 quat_to_euler takes its locked branch, which is stable. It costs at most this
// much rotation (1.7e-7 radians).
constexpr double kLockDegrees = 1e-5;

// The angles to write for q: printed, they read back as a rotation whose angles print the
// same, so write(read(write(x))) == write(x). Rounding to the printed decimals can move the
// angles across ±180 or into the locked range; one more decomposition settles them.
dvec3 written_angles(const dquat& q, const EulerOrder& order) {
  dvec3 angles = as_printed(quat_to_euler(q, order));
  if (90.0 - std::abs(angles[1]) < kLockDegrees) angles[1] = std::copysign(90.0, angles[1]);
  for (int step = 0; step < 3; ++step) {
    const dvec3 again = as_printed(quat_to_euler(euler_to_quat(angles, order), order));
    if (again == angles) break;
    angles = again;
  }
  return angles;
}

[[noreturn]] void refuse(const std::string& what) { throw Error("write_bvh: " + what); }

bool all_finite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// Whether the reader takes `name` back as it is: it reads a name to the end of its line or to
// a brace there, and trims the white space around it.
bool name_reads_back(const std::string& name) {
  if (name.empty() || is_space(name.front()) || is_space(name.back()) || name.find_first_of("\r\n") != std::string::npos)
    return false;
  std::size_t start = 0;
  while (start < name.size()) {
    std::size_t end = start;
    while (end < name.size() && !is_space(name[end])) ++end;
    const std::string_view word(name.data() + start, end - start);
    if (word == "{" || (start == 0 && word == "}")) return false;
    start = end;
    while (start < name.size() && is_space(name[start])) ++start;
  }
  return true;
}

// A clip the reader would take back: one root, parents before children in depth-first
// order, names it can tell apart, channels it can lay out, poses of the right size.
void check_writable(const Clip& clip) {
  const Skeleton& s = clip.skeleton;
  const Poses& p = clip.local;
  if (s.size() == 0) refuse("expected a skeleton with at least one joint, found none");
  if (p.joints != s.size() || p.frames < 0 ||
      p.rotations.size() != static_cast<std::size_t>(p.frames) * static_cast<std::size_t>(p.joints) ||
      p.positions.size() != p.rotations.size())
    refuse("expected poses of " + std::to_string(s.size()) + " joints, found " +
           std::to_string(p.joints) + " joints, " + std::to_string(p.rotations.size()) +
           " rotations and " + std::to_string(p.positions.size()) + " positions for " +
           std::to_string(p.frames) + " frames");
  if (!usable_frame_time(clip.frame_time)) refuse(unusable_frame_time(clip.frame_time));
  std::set<std::string> names;
  std::size_t channels = 0;
  for (const Joint& j : s.joints) {
    channels += j.channels.size();
    if (!name_reads_back(j.name))
      refuse("expected joint names that read back (no line break, no space at either end, no word '{'), found '" +
             j.name + "'");
    if (!names.insert(j.name).second) refuse("expected distinct joint names, found '" + j.name + "' twice");
    const std::string problem = check_channels(j.channels);
    if (!problem.empty()) refuse(joint_label(j) + ": " + problem);
  }
  if (s.joints[0].parent != -1) refuse("expected the first joint to be the root");
  if (channels == 0) refuse("expected CHANNELS on at least one joint, found none");
}

void put_header(std::string& out, const Skeleton& s) {
  std::vector<int> open;  // joints whose '}' is still to come
  auto indent = [&](std::size_t depth) { out.append(depth, '\t'); };
  auto put_offset = [&](std::size_t depth, const dvec3& o) {
    indent(depth);
    out += "OFFSET";
    for (int a = 0; a < 3; ++a) {
      out += ' ';
      put_fixed(out, o[a]);
    }
    out += '\n';
  };
  auto close = [&]() {
    open.pop_back();
    indent(open.size());
    out += "}\n";
  };

  out += "HIERARCHY\n";
  for (int j = 0; j < s.size(); ++j) {
    const Joint& joint = s.joints[static_cast<std::size_t>(j)];
    if (j > 0 && joint.parent < 0) refuse("expected one root, found a second: " + joint.name);
    while (!open.empty() && open.back() != joint.parent) close();
    if (j > 0 && open.empty())
      refuse("expected joints in depth-first order with parents first, found " + joint.name +
             " after its parent's subtree");
    const std::size_t depth = open.size();
    indent(depth);
    out += joint_label(joint) + "\n";
    indent(depth);
    out += "{\n";
    put_offset(depth + 1, joint.offset);
    indent(depth + 1);
    out += "CHANNELS " + std::to_string(joint.channels.size());
    for (const Channel& c : joint.channels) {
      out += ' ';
      out += channel_name(c);
    }
    out += '\n';
    if (joint.has_end_site) {
      indent(depth + 1);
      out += "End Site\n";
      indent(depth + 1);
      out += "{\n";
      put_offset(depth + 2, joint.end_site);
      indent(depth + 1);
      out += "}\n";
    }
    open.push_back(j);
  }
  while (!open.empty()) close();
}

// The shortest %g that reads back as the same double, so the frame time survives exactly.
std::string shortest(double v) {
  char buf[64];
  for (int digits = 6; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// One motion line, without its line ending: the channel values of frame f in file order.
void put_frame(std::string& out, const Clip& clip, const std::vector<Layout>& layouts,
               std::vector<double>& values, int f) {
  const Skeleton& s = clip.skeleton;
  const int count = static_cast<int>(values.size());
  for (int j = 0; j < s.size(); ++j) {
    const Layout& l = layouts[static_cast<std::size_t>(j)];
    double* v = values.data() + l.first;
    const auto invalid = [&](const char* what) {
      refuse("expected a finite " + std::string(what) + " at frame " + std::to_string(f + 1) +
             " of " + s.joints[static_cast<std::size_t>(j)].name);
    };
    if (l.has_position()) {
      const dvec3& p = clip.local.position(f, j);
      if (!all_finite({p.x, p.y, p.z})) invalid("position");
      for (int a = 0; a < 3; ++a) v[l.position[a]] = p[a];
    }
    if (l.has_rotation()) {
      const dquat& q = clip.local.rotation(f, j);
      if (!all_finite({q.w, q.x, q.y, q.z}) || glm::length(q) < 1e-12) invalid("non-zero rotation");
      const dvec3 angles = written_angles(q, l.order);
      for (int k = 0; k < 3; ++k) v[l.rotation[k]] = angles[k];
    }
  }
  for (int i = 0; i < count; ++i) {
    if (i) out += ' ';
    put_fixed(out, values[static_cast<std::size_t>(i)]);
  }
}

}  // namespace

const char* channel_name(const Channel& c) {
  return kChannelNames[c.kind == Channel::Kind::Rotation][static_cast<int>(c.axis)];
}

std::string channel_names(const Joint& joint) {
  std::string out;
  for (const Channel& c : joint.channels) {
    if (!out.empty()) out += ' ';
    out += channel_name(c);
  }
  return out;
}

Clip parse_bvh(std::string_view text, const std::string& source_name, const BvhReadOptions& options) {
  if (text.size() > options.max_bytes)
    throw Error(source_name + ": expected at most " + std::to_string(options.max_bytes) +
                " bytes (BvhReadOptions::max_bytes), found " + std::to_string(text.size()));
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark
  if (std::all_of(text.begin(), text.end(), is_space))
    throw Error(source_name + ":1: expected 'HIERARCHY', found an empty file");
  Parser in(text, source_name);
  Clip clip;
  read_hierarchy(in, clip.skeleton, options.max_joints);
  read_motion(in, clip, options.max_poses);
  return clip;
}

std::string read_bvh_text(const std::string& path, const BvhReadOptions& options) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read the file: " + ec.message());
  if (size > options.max_bytes)
    throw Error(path + ": expected at most " + std::to_string(options.max_bytes) +
                " bytes (BvhReadOptions::max_bytes), found a file of " + std::to_string(size));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path + ": cannot open the file: " + std::strerror(errno));
  std::string text(static_cast<std::size_t>(size), '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));  // never more than was checked
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(path + ": cannot read the file");
  return text;
}

Clip read_bvh_file(const std::string& path, const BvhReadOptions& options) {
  return parse_bvh(read_bvh_text(path, options), path, options);
}

std::string write_bvh(const Clip& clip) {
  check_writable(clip);
  const Skeleton& s = clip.skeleton;
  int count = 0;
  const std::vector<Layout> layouts = layouts_of(s, count);

  std::string out;
  out.reserve(4096 + static_cast<std::size_t>(clip.frames()) * static_cast<std::size_t>(count) * 12);
  put_header(out, s);
  out += "MOTION\nFrames: " + std::to_string(clip.frames()) + "\nFrame Time: " +
         shortest(clip.frame_time) + "\n";

  std::vector<double> values(static_cast<std::size_t>(count));
  for (int f = 0; f < clip.frames(); ++f) {
    put_frame(out, clip, layouts, values, f);
    out += '\n';
  }
  return out;
}

std::string write_bvh_over(std::string_view source, const Clip& clip, const std::vector<bool>& rewrite) {
  check_writable(clip);
  if (rewrite.size() != static_cast<std::size_t>(clip.frames()))
    refuse("expected one rewrite flag per frame (" + std::to_string(clip.frames()) + "), found " +
           std::to_string(rewrite.size()));
  // The source's own header, read as the reader reads it, tells where its motion lines begin.
  // A UTF-8 byte order mark, which parse_bvh skips, is kept in the output as it was.
  const std::size_t bom = source.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;
  const std::string name = "the source text";
  Parser in(source.substr(bom), name);
  Skeleton skeleton;
  read_hierarchy(in, skeleton, std::numeric_limits<int>::max());
  read_motion_header(in);
  if (skeleton.names() != clip.skeleton.names() || skeleton.parents() != clip.skeleton.parents())
    refuse("expected the clip to have the source text's skeleton");
  const std::size_t newline = source.find('\n', bom + in.pos());
  std::size_t pos = newline == std::string_view::npos ? source.size() : newline + 1;

  int count = 0;
  const std::vector<Layout> layouts = layouts_of(clip.skeleton, count);
  std::vector<double> values(static_cast<std::size_t>(count));
  std::string out(source.substr(0, pos));
  out.reserve(source.size() + source.size() / 8);
  int f = 0;
  while (pos < source.size()) {
    const std::size_t nl = source.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? source.size() : nl + 1;
    const std::string_view line = source.substr(pos, end - pos);
    const bool blank = std::all_of(line.begin(), line.end(), is_space);
    if (!blank && f >= clip.frames()) refuse("expected the source text to have the clip's frame count");
    if (!blank && rewrite[static_cast<std::size_t>(f)]) {
      put_frame(out, clip, layouts, values, f);
      const std::size_t body = line.find_last_not_of("\r\n") + 1;
      out.append(line.substr(body));  // the line's own ending, CRLF kept
    } else {
      out.append(line);
    }
    f += !blank;
    pos = end;
  }
  if (f != clip.frames()) refuse("expected the source text to have the clip's frame count");
  return out;
}

void write_bvh_file(const Clip& clip, const std::string& path, bool overwrite) {
  write_file_atomically(path, write_bvh(clip), overwrite);  // a clip that cannot be written touches no file
}

void write_file_atomically(const std::string& path, std::string_view text, bool overwrite) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const std::string exists = path + ": the file exists; pass overwrite = true to replace it";
  if (!overwrite && fs::exists(fs::symlink_status(path, ec))) throw Error(exists);

  // The temporary file sits beside the target, so the rename stays on one file system.
  std::string temp;
  std::FILE* f = nullptr;
  const auto nonce = static_cast<unsigned long long>(
      std::chrono::steady_clock::now().time_since_epoch().count());
  for (int attempt = 0; attempt < 16 && !f; ++attempt) {
    temp = path + "." + std::to_string(nonce + static_cast<unsigned long long>(attempt)) + ".tmp";
    f = std::fopen(temp.c_str(), "wbx");  // "x": never reuse someone else's file
    if (!f && errno != EEXIST) break;
  }
  if (!f) throw Error(path + ": cannot create a temporary file beside it: " + std::strerror(errno));
  bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  ok = std::fflush(f) == 0 && ok;
#if SILK_POSIX_FILES
  ok = ok && ::fsync(::fileno(f)) == 0;  // on disk before the name points at it
#endif
  ok = std::fclose(f) == 0 && ok;
  if (!ok) {
    fs::remove(temp, ec);
    throw Error(path + ": cannot write the temporary file " + temp);
  }
  const auto give_up = [&](const std::string& why) {
    fs::remove(temp, ec);
    throw Error(why);
  };
  if (overwrite) {
    fs::rename(temp, path, ec);  // atomic: readers see the old file or the new one
    if (ec) give_up(path + ": cannot replace the file: " + ec.message());
    return;
  }
  // Without overwrite, the file may have appeared since the check above, and a rename would
  // replace it silently. Taking the name must fail when it exists: renameat2 with
  // RENAME_NOREPLACE; else a hard link (link() never replaces), then dropping the temporary
  // name; else (a file system without hard links) an empty file created exclusively holds
  // the name until the rename replaces it, so only our own placeholder can be replaced.
#if defined(SILK_HAVE_RENAMEAT2)
  if (::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0) return;
  if (errno == EEXIST) give_up(exists);
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP && errno != EPERM)
    give_up(path + ": cannot create the file: " + std::strerror(errno));
#endif
#if SILK_POSIX_FILES
  if (::link(temp.c_str(), path.c_str()) == 0) {
    ::unlink(temp.c_str());
    return;
  }
  if (errno == EEXIST) give_up(exists);
  if (errno != EPERM && errno != ENOSYS && errno != ENOTSUP && errno != EOPNOTSUPP)
    give_up(path + ": cannot create the file: " + std::strerror(errno));
#endif
  std::FILE* placeholder = std::fopen(path.c_str(), "wbx");
  if (!placeholder) give_up(errno == EEXIST ? exists : path + ": cannot create the file: " + std::strerror(errno));
  std::fclose(placeholder);
  fs::rename(temp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove(path, ec);
    give_up(path + ": cannot create the file: " + why);
  }
}

}  // namespace silk
