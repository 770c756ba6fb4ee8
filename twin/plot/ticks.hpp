#pragma once
// Tick selection for report figures. Pure functions of the axis range, so a test can
// pin them down without drawing.
//  - Linear axes: steps of 1, 2 or 5 x 10^k, the smallest such step that gives at most
//    `target` intervals over [lo, hi] (the next smaller one while fewer than two ticks
//    fall inside); ticks at the multiples of the step inside the range (within 1e-9
//    step, so a range ending on a tick keeps it); labels with as many decimals as the
//    step needs (one for 0.2 or 0.5, two for 0.05), scientific notation ("2e+06") from
//    1e6 or for steps below 1e-4.
//  - Log10 axes: major ticks on the decades inside the range, every m-th decade when
//    there are more than `target` of them; minor ticks on 2..9 x 10^k when majors are
//    one decade apart. Ranges spanning less than two decade ticks get 1, 2, 5 x 10^k
//    majors, and if still fewer than two, the linear ticks of the range.
//    Labels: 0.0001 .. 10000 written out, "1e-05" or "1e+05" beyond.
#include <string>
#include <vector>

namespace twin::plot {

struct Ticks {
  std::vector<double> major;         // data values, increasing, inside [lo, hi]
  std::vector<std::string> labels;   // one per major tick
  std::vector<double> minor;         // data values, no labels (log axes)
};

// Smallest 1, 2 or 5 x 10^k that is >= raw (raw > 0).
double nice_step(double raw);

// Requires finite lo < hi and target >= 1; throws std::invalid_argument otherwise.
Ticks linear_ticks(double lo, double hi, int target = 6);
// Requires 0 < lo < hi, finite; throws std::invalid_argument otherwise.
Ticks log_ticks(double lo, double hi, int target = 6);

// Label of a linear tick at a multiple of step: "0", "0.25", "-1.5", "2e+06".
std::string format_linear_tick(double value, double step);
// Label of a log tick: "0.01", "1", "200", "1e-05", "1e+06".
std::string format_log_tick(double value);

}  // namespace twin::plot
