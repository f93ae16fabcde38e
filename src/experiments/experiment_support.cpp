#include "experiment_support.hpp"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

namespace dcoupling::experiments {

namespace {
// Set for the duration of reproduce_all; a global so the experiments keep their signatures.
std::atomic<plot::Renderer*> current_renderer{nullptr};
}  // namespace

void use_renderer(plot::Renderer* r) { current_renderer.store(r); }

plot::Renderer& renderer() {
  static plot::Renderer fallback;
  plot::Renderer* r = current_renderer.load();
  return r ? *r : fallback;
}

bool render_or_warn(const plot::Figure& figure, const std::filesystem::path& folder) {
  return renderer().render(figure, folder);
}

namespace {
std::vector<double> split_numbers(const std::string& line) {
  std::vector<double> values;
  std::stringstream s(line);
  for (std::string cell; std::getline(s, cell, ',');) values.push_back(std::strtod(cell.c_str(), nullptr));
  return values;
}
}  // namespace

double max_line_difference(const std::string& csv, const std::vector<int>& a, const std::vector<int>& b) {
  std::stringstream lines(csv);
  std::string line;
  std::getline(lines, line);  // header
  double worst = 0;
  while (std::getline(lines, line)) {
    const auto v = split_numbers(line);
    double sq = 0;
    for (std::size_t i = 0; i < a.size(); ++i) sq += std::pow(v.at(a[i]) - v.at(b[i]), 2);
    worst = std::max(worst, std::sqrt(sq));
  }
  return worst;
}

std::string relabel_agent(const std::string& csv, int agent) {
  std::stringstream lines(csv);
  std::string line, out;
  std::getline(lines, line);
  while (std::getline(lines, line)) {
    const auto first = line.find(','), second = line.find(',', first + 1);
    out += line.substr(0, first + 1) + std::to_string(agent) + line.substr(second) + "\n";
  }
  return out;
}

}  // namespace dcoupling::experiments
