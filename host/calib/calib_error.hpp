#pragma once
// The one error type of the calibration tools: a refusal with a message that
// names what to fix (the file, the view, the key, the count found and needed).
// Set-up only; nothing here runs in the servo loop.

#include <stdexcept>

namespace vvs::calib {

class CalibError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace vvs::calib
