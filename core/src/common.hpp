// Small helpers that the core's sources (and the Python extension) share; not public API.
#pragma once
#include <cstddef>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "silk/clip.hpp"
#include "silk/error.hpp"

namespace silk {

/// Throws silk::Error(message) unless `ok`: a precondition stated as one sentence. `message`
/// is a string or a callable returning one; a callable is called only when the check fails,
/// so a check in a loop whose sentence names numbers builds no string while it passes.
template <typename Message>
void require(bool ok, const Message& message) {
  if (ok) return;
  if constexpr (std::is_invocable_v<const Message&>) throw Error(message());
  else throw Error(message);
}

/// The range usable_frame_time accepts, for the errors that refuse a frame time outside it.
inline std::string frame_time_range() {
  char text[64];
  std::snprintf(text, sizeof text, "from %g to %g s", kShortestFrameTime, kLongestFrameTime);
  return text;
}

/// The sentence that refuses `seconds` as a clip's frame time.
inline std::string unusable_frame_time(double seconds) {
  char found[32];
  std::snprintf(found, sizeof found, "%g", seconds);
  return "expected a frame time " + frame_time_range() + ", found " + found;
}

/// The offset of row `row` in a row-major array of rows of `width` numbers, in size_t so
/// that large feature arrays do not overflow int.
inline std::size_t at(int row, int width) { return static_cast<std::size_t>(row) * width; }

/// True when none of v[0, n) (floats or doubles) is an infinity or a NaN: a number is not
/// finite when its exponent bits are all ones. Branch-free, so that it vectorises; a caller
/// that finds a bad value searches for the first one only then, to name it.
template <typename Real>
bool all_finite(const Real* v, std::size_t n) {
  static_assert(std::is_same_v<Real, float> || std::is_same_v<Real, double>);
  using Bits = std::conditional_t<std::is_same_v<Real, float>, std::uint32_t, std::uint64_t>;
  constexpr Bits exponent = static_cast<Bits>(std::is_same_v<Real, float> ? 0x7f800000u : 0x7ff0000000000000u);
  Bits bad = 0;
  for (std::size_t k = 0; k < n; ++k) {
    Bits bits;
    std::memcpy(&bits, v + k, sizeof bits);
    bad |= static_cast<Bits>((bits & exponent) == exponent);
  }
  return bad == 0;
}

}  // namespace silk
