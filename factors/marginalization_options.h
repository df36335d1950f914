// Options of the Schur-complement marginalization.
#pragma once

#include <string>
#include <vector>

namespace vins::factors {

struct MarginalizationOptions {
  double eigenvalue_floor =
      1e-8;  ///< eigenvalues of H at or below this are treated as 0 [1/unit^2]

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const {
    std::vector<std::string> errors;
    if (!(eigenvalue_floor >= 0.0)) {
      errors.emplace_back("eigenvalue_floor must be >= 0");
    }
    return errors;
  }
};

}  // namespace vins::factors
