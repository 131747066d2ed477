#include "core/cubic_spline.hpp"

#include <algorithm>
#include <utility>

namespace sightline::core {

CubicSpline::CubicSpline(std::vector<double> xs, std::vector<double> ys)
    : xs_(std::move(xs)), ys_(std::move(ys)) {
  const size_t n = xs_.size();
  bool ok = n >= 2 && ys_.size() == n;
  for (size_t i = 1; ok && i < n; ++i) ok = xs_[i] > xs_[i - 1];
  if (!ok) {
    xs_.clear();
    ys_.clear();
    return;
  }
  // Tridiagonal system for the second derivatives (Thomas algorithm), natural end conditions.
  second_.assign(n, 0.0);
  std::vector<double> c_prime(n, 0.0), d_prime(n, 0.0);
  for (size_t i = 1; i + 1 < n; ++i) {
    const double h0 = xs_[i] - xs_[i - 1];
    const double h1 = xs_[i + 1] - xs_[i];
    const double a = h0 / 6, b = (h0 + h1) / 3, c = h1 / 6;
    const double d = (ys_[i + 1] - ys_[i]) / h1 - (ys_[i] - ys_[i - 1]) / h0;
    const double denom = b - a * c_prime[i - 1];
    c_prime[i] = c / denom;
    d_prime[i] = (d - a * d_prime[i - 1]) / denom;
  }
  for (size_t i = n - 2; i >= 1; --i) {
    second_[i] = d_prime[i] - c_prime[i] * second_[i + 1];
    if (i == 1) break;
  }
}

double CubicSpline::operator()(double x) const {
  if (xs_.empty()) return 0.0;
  const size_t n = xs_.size();
  if (x <= xs_.front() || x >= xs_.back()) {
    // Linear continuation with the end slope of the spline.
    const bool low = x <= xs_.front();
    const size_t i = low ? 0 : n - 2;
    const double h = xs_[i + 1] - xs_[i];
    const double slope =
        (ys_[i + 1] - ys_[i]) / h + (low ? -h * (2 * second_[0] + second_[1]) / 6
                                         : h * (second_[n - 2] + 2 * second_[n - 1]) / 6);
    return low ? ys_[0] + slope * (x - xs_[0]) : ys_[n - 1] + slope * (x - xs_[n - 1]);
  }
  const size_t i =
      static_cast<size_t>(std::upper_bound(xs_.begin(), xs_.end(), x) - xs_.begin()) - 1;
  const double h = xs_[i + 1] - xs_[i];
  const double a = (xs_[i + 1] - x) / h;
  const double b = (x - xs_[i]) / h;
  return a * ys_[i] + b * ys_[i + 1] +
         ((a * a * a - a) * second_[i] + (b * b * b - b) * second_[i + 1]) * h * h / 6;
}

}  // namespace sightline::core
