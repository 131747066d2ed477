#pragma once
// Natural cubic spline through knots (x_k, y_k), x strictly increasing. Outside the knot range it
// continues linearly with the end slope, so a noise model never explodes past its calibration.
#include <vector>

namespace sightline::core {

class CubicSpline {
 public:
  CubicSpline() = default;
  // Precondition: xs.size() == ys.size() >= 2 and xs strictly increasing (checked by IsValid).
  CubicSpline(std::vector<double> xs, std::vector<double> ys);

  double operator()(double x) const;
  bool IsValid() const { return xs_.size() >= 2; }
  const std::vector<double>& xs() const { return xs_; }
  const std::vector<double>& ys() const { return ys_; }

 private:
  std::vector<double> xs_;
  std::vector<double> ys_;
  std::vector<double> second_;  // second derivatives at the knots (0 at both ends: natural)
};

}  // namespace sightline::core
