#include "sprayplan/deposition.h"

#include <algorithm>
#include <fstream>
#include <numbers>
#include <sstream>

#include "mesh_io_internal.h"
#include "sprayplan/error.h"

namespace sprayplan {

namespace {

constexpr double kDeg = std::numbers::pi / 180;

bool file_readable(const std::string& path) {
  std::ifstream in(path);
  return static_cast<bool>(in);
}

/// A two-column CSV: an optional header line, then `x,y` rows with x strictly increasing.
void read_table(const std::string& path, const char* what, std::vector<double>& x, std::vector<double>& y) {
  std::ifstream in(path);
  if (!in) throw input_error("cannot read " + std::string(what) + " table '" + path + "': no such readable file");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    std::replace(line.begin(), line.end(), ';', ',');
    const size_t comma = line.find(',');
    auto where = [&] { return std::string(what) + " table '" + path + "' line " + std::to_string(number); };
    if (comma == std::string::npos) throw input_error(where() + ": expected two comma-separated columns");
    const std::string a = line.substr(0, comma), b = line.substr(comma + 1);
    char* end_a = nullptr;
    char* end_b = nullptr;
    const double va = std::strtod(a.c_str(), &end_a);
    const double vb = std::strtod(b.c_str(), &end_b);
    const bool numeric = end_a != a.c_str() && end_b != b.c_str() &&
                         std::string(end_a).find_first_not_of(" \t") == std::string::npos &&
                         std::string(end_b).find_first_not_of(" \t,") == std::string::npos;
    if (!numeric) {
      if (x.empty() && number == 1) continue;  // a header
      // Clipped and printable: a binary file's "line" can be megabytes of control bytes.
      throw input_error(where() + ": not a number: '" + io::quote_token(line) + "'");
    }
    if (!std::isfinite(va) || !std::isfinite(vb)) throw input_error(where() + ": values must be finite");
    if (!x.empty() && !(va > x.back())) throw input_error(where() + ": the angle column must increase strictly");
    x.push_back(va);
    y.push_back(vb);
  }
  if (x.size() < 2) throw input_error(std::string(what) + " table '" + path + "': needs at least two rows");
}

/// Linear interpolation of (x, y) at u; outside [x0, xn] returns `below` / `above`.
double interpolate_at(const std::vector<double>& x, const std::vector<double>& y, double u, double below,
                      double above) {
  if (u < x.front()) return below;
  if (u > x.back()) return above;
  const size_t i = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), u) - x.begin());
  if (i >= x.size()) return y.back();
  const size_t k = i - 1;
  const double fr = (u - x[k]) / (x[i] - x[k]);
  return y[k] + fr * (y[i] - y[k]);
}

}  // namespace

double integrate_profile(const std::vector<double>& h, double gamma) {
  const int k = static_cast<int>(h.size()) - 1;
  const double dt = gamma / k;
  double sum = 0;
  for (int i = 0; i < k; ++i) {
    const double t0 = i * dt, t1 = (i + 1) * dt;
    // ∫ (h0 + s (θ − t0)) sin θ dθ with s the slope; ∫ θ sin θ = sin θ − θ cos θ.
    const double s = (h[i + 1] - h[i]) / dt;
    const double i0 = std::cos(t0) - std::cos(t1);
    const double i1 = (std::sin(t1) - t1 * std::cos(t1)) - (std::sin(t0) - t0 * std::cos(t0));
    sum += (h[i] - s * t0) * i0 + s * i1;
  }
  return 2 * std::numbers::pi * sum;
}

bool DepositionOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(opening_angle_deg > 0 && opening_angle_deg < 89))
    why << "opening_angle_deg must lie in (0, 89) degrees, got " << opening_angle_deg;
  else if (!(flow_rate_mm3_per_s > 0) || !std::isfinite(flow_rate_mm3_per_s))
    why << "flow_rate_mm3_per_s must be a positive number of mm³/s, got " << flow_rate_mm3_per_s;
  else if (profile_samples < 256 || profile_samples > 1 << 20)
    why << "profile_samples must lie in [256, 1048576], got " << profile_samples;
  else if (!profile_csv.empty() && !file_readable(profile_csv))
    why << "profile_csv '" << profile_csv << "' is not a readable file";
  else if (!efficiency_csv.empty() && !file_readable(efficiency_csv))
    why << "efficiency_csv '" << efficiency_csv << "' is not a readable file";
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

DepositionModel::DepositionModel(const DepositionOptions& opt)
    : gamma_deg_(opt.opening_angle_deg),
      gamma_rad_(opt.opening_angle_deg * kDeg),
      cos_gamma_(std::cos(opt.opening_angle_deg * kDeg)),
      cos2_gamma_(cos_gamma_ * cos_gamma_),
      flow_(opt.flow_rate_mm3_per_s) {
  const int k = std::max(256, opt.profile_samples) - 1;
  h_.resize(static_cast<size_t>(k) + 1);
  if (opt.profile_csv.empty()) {
    for (int i = 0; i <= k; ++i) {
      const double u = static_cast<double>(i) / k;
      h_[i] = (1 - u * u) * (1 - u * u);
    }
  } else {
    std::vector<double> x, y;
    read_table(opt.profile_csv, "spray profile", x, y);
    if (x.front() < 0) throw input_error("spray profile table '" + opt.profile_csv + "': angles must be >= 0");
    if (*std::min_element(y.begin(), y.end()) < 0)
      throw input_error("spray profile table '" + opt.profile_csv + "': H must be >= 0");
    for (int i = 0; i <= k; ++i) h_[i] = interpolate_at(x, y, gamma_deg_ * i / k, y.front(), 0.0);
  }
  const double integral = integrate_profile(h_, gamma_rad_);
  if (!(integral > 0))
    throw input_error("spray profile" + (opt.profile_csv.empty() ? std::string() : " table '" + opt.profile_csv + "'") +
                      ": H is zero over the whole cone");
  for (double& v : h_) v /= integral;
  inv_h_step_ = k / gamma_rad_;

  zeta_.resize(91);
  if (opt.efficiency_csv.empty()) {
    const std::vector<double> x{0, 30, 60, 90}, y{1, 1, 0.6, 0};
    for (int i = 0; i <= 90; ++i) zeta_[i] = interpolate_at(x, y, i, 1, 0);
  } else {
    std::vector<double> x, y;
    read_table(opt.efficiency_csv, "deposition efficiency", x, y);
    for (double v : y)
      if (v < 0 || v > 1)
        throw input_error("deposition efficiency table '" + opt.efficiency_csv + "': zeta must lie in [0, 1]");
    for (int i = 0; i <= 90; ++i) zeta_[i] = interpolate_at(x, y, i, y.front(), y.back());
  }
  inv_zeta_step_ = 1.0 / kDeg;
}

DepositionModel::DepositionModel(double gamma_deg, double flow, std::vector<double> h, std::vector<double> zeta)
    : gamma_deg_(gamma_deg),
      gamma_rad_(gamma_deg * kDeg),
      cos_gamma_(std::cos(gamma_deg * kDeg)),
      cos2_gamma_(cos_gamma_ * cos_gamma_),
      flow_(flow),
      h_(std::move(h)),
      zeta_(std::move(zeta)) {
  if (!(gamma_deg > 0 && gamma_deg < 89) || !(flow > 0) || !std::isfinite(flow))
    throw input_error("deposition model: opening angle " + std::to_string(gamma_deg) + " deg or flow rate " +
                      std::to_string(flow) + " out of range");
  if (h_.size() < 256) throw input_error("deposition model: the profile table needs at least 256 entries");
  if (zeta_.size() != 91) throw input_error("deposition model: the efficiency table needs 91 entries (0..90 deg)");
  for (double v : h_)
    if (!(v >= 0) || !std::isfinite(v)) throw input_error("deposition model: profile values must be finite and >= 0");
  for (double v : zeta_)
    if (!(v >= 0 && v <= 1)) throw input_error("deposition model: efficiency values must lie in [0, 1]");
  const double integral = integrate_profile(h_, gamma_rad_);
  if (!(integral > 0)) throw input_error("deposition model: the profile is zero over the whole cone");
  // A table that comes normalised (from another process's model) keeps its bits, so that a
  // worker computes exactly what the coordinator would.
  if (std::abs(integral - 1) > 1e-12)
    for (double& v : h_) v /= integral;
  inv_h_step_ = static_cast<double>(h_.size() - 1) / gamma_rad_;
  inv_zeta_step_ = 1.0 / kDeg;
}

std::vector<double> DepositionModel::profile_theta_deg() const {
  const int k = static_cast<int>(h_.size()) - 1;
  std::vector<double> t(h_.size());
  for (int i = 0; i <= k; ++i) t[i] = gamma_deg_ * i / k;
  return t;
}

std::vector<double> DepositionModel::efficiency_impact_deg() const {
  std::vector<double> t(zeta_.size());
  for (size_t i = 0; i < t.size(); ++i) t[i] = static_cast<double>(i);
  return t;
}

double DepositionModel::profile_integral() const { return integrate_profile(h_, gamma_rad_); }

}  // namespace sprayplan
