// dcoupling: command-line front end. Exit codes: 0 ran, 2 bad input, 1 anything else.
#include <iostream>

#include "commands/command.hpp"
#include "dcoupling/io/input_error.hpp"
#include "mpi/cluster.hpp"

int main(int argc, char** argv) {
  using namespace dcoupling::cli;
  CLI::App app{"dcoupling: distance-coupled position and formation control"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "dcoupling 0.1.0");
  Action action;
  register_run(app, action);
  register_check(app, action);
  register_sweep(app, action);
  register_reproduce(app, action);
  register_locate(app, action);
  register_calibrate(app, action);
  register_export(app, action);
  register_survey(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Under mpirun/srun every rank parses the same line: rank 0 alone reports, and its exit code is the job's.
    if (launcher_rank() > 0) return kOk;
    const int code = app.exit(e);
    return code == 0 ? kOk : kBadInput;
  }
  try {
    return action ? action() : kBadInput;
  } catch (const dcoupling::io::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kFailure;
  }
}
