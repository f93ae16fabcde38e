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

}  // namespace dcoupling::experiments
