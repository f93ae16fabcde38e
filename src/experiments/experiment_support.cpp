#include "experiment_support.hpp"

#include <atomic>
#include <iostream>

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

ExperimentResult new_experiment(std::string id, std::string title, std::string claim,
                                std::vector<std::string> parameters,
                                std::initializer_list<std::string> more) {
  ExperimentResult r;
  r.id = std::move(id);
  r.title = std::move(title);
  r.claim = std::move(claim);
  r.parameters = std::move(parameters);
  r.parameters.insert(r.parameters.end(), more.begin(), more.end());
  return r;
}

}  // namespace dcoupling::experiments
