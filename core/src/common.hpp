// Small helpers that the core's sources (and the Python extension) share; not public API.
#pragma once
#include <cstddef>
#include <string>
#include <type_traits>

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

/// The offset of row `row` in a row-major array of rows of `width` numbers, in size_t so
/// that large feature arrays do not overflow int.
inline std::size_t at(int row, int width) { return static_cast<std::size_t>(row) * width; }

}  // namespace silk
