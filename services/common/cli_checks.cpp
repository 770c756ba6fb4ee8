#include "services/common/cli_checks.hpp"

#include <cmath>
#include <string>

namespace twin::services {

CLI::Validator finite_non_negative() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0.0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          return "not a number: '" + text + "'";
        }
        if (used != text.size()) return "not a number: '" + text + "'";
        if (!std::isfinite(v) || v < 0.0) return "must be a finite number >= 0, not '" + text + "'";
        return {};
      },
      "FINITE >= 0");
}

}  // namespace twin::services
