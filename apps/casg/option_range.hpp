#pragma once
// The one rule for a numeric option's value: a finite number inside the option's declared range,
// checked while the command line is parsed, before any work starts. CLI::Range and
// CLI::PositiveNumber let NaN through (every comparison with NaN is false) and inf past an open
// end, so every numeric option takes one of these instead. The range is the validator's
// description, so --help shows it as the option's type ("--fps FLOAT:[1, 1000]"), and a value
// outside it is refused as "--fps: must be in [1, 1000], got nan".
#include <CLI/CLI.hpp>

namespace casg::cli {

// [lo, hi].
CLI::Validator in_range(double lo, double hi);

// The largest seed: 2^53 - 1, so that every seed the range admits is exact as a double.
inline constexpr double kMaxSeed = 9007199254740991.0;

// (lo, hi]: for a value that must be above lo but may come as close to it as it likes (a
// learning rate, a decay factor).
CLI::Validator above(double lo, double hi);

// A comma-separated list of names (--joints): at least one, and no empty one, so that ","
// or "a,,b" is refused instead of meaning the default list.
CLI::Validator name_list();

}  // namespace casg::cli
