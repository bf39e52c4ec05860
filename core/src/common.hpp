// Small helpers that the core's sources (and the Python extension) share; not public API.
#pragma once
#include <cstddef>
#include <string>

#include "silk/error.hpp"

namespace silk {

/// Throws silk::Error(message) unless `ok`: a precondition stated as one sentence.
inline void require(bool ok, const std::string& message) {
  if (!ok) throw Error(message);
}

/// The offset of row `row` in a row-major array of rows of `width` numbers, in size_t so
/// that large feature arrays do not overflow int.
inline std::size_t at(int row, int width) { return static_cast<std::size_t>(row) * width; }

}  // namespace silk
