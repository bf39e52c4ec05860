// The one exception type of the core.
#pragma once
#include <stdexcept>
#include <string>

namespace silk {

/// Every failure the core reports is a silk::Error whose what() is one sentence a person
/// can act on. Errors about an input name it: "walk.bvh:12: expected '{' after JOINT Hips".
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace silk
