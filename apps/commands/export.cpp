// `dcoupling export SCENARIO.yaml [--out FILE] [--prefix NAME] [--precision float|double]`: the
// scenario's estimator and controller as a self-contained C header for firmware.
#include <iostream>

#include "command.hpp"
#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/scenario/scenario.hpp"

namespace dcoupling::cli {
namespace {

struct ExportArgs {
  std::string scenario, out, prefix = "dc", precision = "double";
};

int run_export(const ExportArgs& args) {
  if (!codegen::is_c_prefix(args.prefix)) {
    std::cerr
        << "error: --prefix: expected a C identifier ([A-Za-z_][A-Za-z0-9_]*, at most 32 characters), got '"
        << args.prefix << "'\n";
    return kBadInput;
  }
  const auto precision = args.precision == "float" ? codegen::HeaderPrecision::single_precision
                                                   : codegen::HeaderPrecision::double_precision;
  const scenario::YamlValue root = scenario::load_yaml_file(args.scenario);
  const scenario::Scenario scenario = scenario::parse_scenario(root);
  const codegen::ControllerExport model = codegen::controller_export(scenario, &root);
  codegen::check_representable(model, precision, &root);
  codegen::HeaderAccuracy accuracy;
  const std::string header = codegen::c_header(model, args.prefix, precision, &accuracy);
  if (args.out.empty()) {
    std::cout << header;
  } else {
    io::write_file_atomically(args.out, header);
    std::cerr << "wrote " << args.out << "\n";
  }
  // A firmware engineer reads this before flashing: the figure the header states.
  std::cerr << "accuracy (" << args.precision << ", exact ranges, twice the anchors' box): estimate "
            << accuracy.estimate_bound << " m, estimate_available " << accuracy.available_bound << " m\n";
  if (precision == codegen::HeaderPrecision::single_precision && accuracy.available_bound > 1e-3)
    std::cerr
        << "warning: float arithmetic loses more than 1 mm for these anchors; consider --precision double\n";
  return kOk;
}

}  // namespace

void register_export(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<ExportArgs>();
  cmd->add_option(
         "scenario", args->scenario,
         "Scenario file (YAML; - reads standard input): homing, or formation with law: distance-coupled")
      ->required();
  cmd->add_option("--out", args->out, "Header file to write (default: standard output); replaced atomically");
  cmd->add_option("--prefix", args->prefix, "Prefix of every name in the header (default dc)");
  cmd->add_option(
         "--precision", args->precision,
         "float (single-precision FPU, e.g. Cortex-M4F) or double (default); the type of every number")
      ->check(CLI::IsMember({"float", "double"}));
  cmd->callback([&action, args] { action = [args] { return run_export(*args); }; });
}

}  // namespace dcoupling::cli
