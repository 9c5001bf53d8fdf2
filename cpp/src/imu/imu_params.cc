#include "previo/imu/imu_params.h"

#include <cmath>
#include <fstream>
#include <map>
#include <stdexcept>

namespace previo {

namespace {
void checkDensity(const char* name, double value) {
  if (!std::isfinite(value) || value < 0.0)
    throw std::invalid_argument(std::string("ImuParams: ") + name + " must be finite and >= 0, got " +
                                std::to_string(value));
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}
}  // namespace

ImuParams::ImuParams(double gyro_noise_density_, double accel_noise_density_, double gyro_random_walk_,
                     double accel_random_walk_, double gravity_)
    : gyro_noise_density(gyro_noise_density_),
      accel_noise_density(accel_noise_density_),
      gyro_random_walk(gyro_random_walk_),
      accel_random_walk(accel_random_walk_),
      gravity(gravity_) {
  checkDensity("gyro_noise_density", gyro_noise_density);
  checkDensity("accel_noise_density", accel_noise_density);
  checkDensity("gyro_random_walk", gyro_random_walk);
  checkDensity("accel_random_walk", accel_random_walk);
  if (!std::isfinite(gravity) || gravity <= 0.0)
    throw std::invalid_argument("ImuParams: gravity must be finite and > 0, got " + std::to_string(gravity));
}

ImuParams ImuParams::fromYaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("ImuParams.from_yaml: cannot open " + path);
  // Top-level scalar keys only (no indentation), which is where Kalibr puts the noise model.
  std::map<std::string, std::pair<double, int>> values;
  std::string line;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    if (line.empty() || line[0] == ' ' || line[0] == '\t' || line[0] == '#' || line[0] == '%') continue;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = trim(line.substr(0, colon));
    const std::string text = trim(line.substr(colon + 1));
    if (text.empty()) continue;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (end != text.c_str() && trim(end).empty()) values[key] = {v, lineno};
  }
  auto get = [&](const char* key) {
    const auto it = values.find(key);
    if (it == values.end())
      throw std::invalid_argument(path + ": missing numeric key '" + key + "'");
    return it->second.first;
  };
  double g = 9.81;
  for (const char* key : {"gravity", "gravity_magnitude"})
    if (values.count(key)) g = values[key].first;
  try {
    return ImuParams(get("gyroscope_noise_density"), get("accelerometer_noise_density"),
                     get("gyroscope_random_walk"), get("accelerometer_random_walk"), g);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

}  // namespace previo
