// `dcoupling view OUT_DIR [--out FILE.html]`: the interactive page of a run, sweep or
// reproduce folder (plot/html_view.hpp), one self-contained file that opens from file://.
#include <iostream>

#include "command.hpp"
#include "dcoupling/plot/html_view.hpp"

namespace dcoupling::cli {
namespace {

struct ViewArgs {
  std::string folder, out;
  double max_values = 4e6;
};

int run_view(const ViewArgs& args) {
  plot::ViewOptions options;
  options.value_budget = static_cast<std::size_t>(args.max_values);
  const auto written = plot::write_view(args.folder, args.out, options);
  std::cout << "view: wrote " << written.string() << " (open it in a browser; it needs no network)\n";
  return kOk;
}

}  // namespace

void register_view(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<ViewArgs>();
  cmd->add_option("folder", args->folder, "Output folder of dcoupling run, sweep or reproduce")->required();
  cmd->add_option(
      "--out", args->out,
      "Page to write (default FOLDER/view.html; reproduce: FOLDER/report.html); replaced atomically");
  cmd->add_option(
         "--max-values", args->max_values,
         "Recorded numbers the page keeps at most (positions, estimates, headings, V or W); frames are "
         "thinned evenly to fit, first and last kept (4e6: about 11 MB)")
      ->check(CLI::Range(1e3, 1e9))
      ->capture_default_str();
  cmd->callback([&action, args] { action = [args] { return run_view(*args); }; });
}

}  // namespace dcoupling::cli
