// dcoupling: command-line front end. Exit codes: 0 ran, 2 bad input, 1 anything else
// (including a failed write, to a file or to standard output, and a folder another dcoupling is
// writing), 128 + signal on SIGINT (130), SIGTERM (143), SIGHUP (129) and SIGPIPE (141, also a
// standard output closed by its reader): the output folder then holds its previous files.
#include <cstdio>
#include <cstring>
#include <iostream>

#include "commands/command.hpp"
#include "commands/verbs.hpp"
#include "dcoupling/io/detail/interrupt_cleanup.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/version.hpp"
#include "mpi/cluster.hpp"

namespace {

// Output that did not reach standard output is an error, not a silent success.
int finish_stdout(int code) {
  std::cout.flush();
  const bool failed = !std::cout || std::fflush(stdout) != 0 || std::ferror(stdout);
  if (!failed) return code;
  // Standard output closed by its reader (`| head -1`): exit 141 as SIGPIPE would, no message.
  dcoupling::io::finish_process(code);
  std::cerr << "error: cannot write to standard output (" << std::strerror(errno ? errno : EIO) << ")\n";
  return dcoupling::cli::kFailure;
}

// CLI11 says "The following arguments were not expected"; name the verb and the choices.
bool unknown_verb(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  const std::string verb = argv[1];
  std::string names;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->get_name() == verb) return false;
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  std::cerr << "error: unknown command '" << verb << "'; commands: " << names << " (see dcoupling --help)\n";
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dcoupling::cli;
  dcoupling::io::install_interrupt_cleanup();
  CLI::App app{"dcoupling: distance-coupled position and formation control"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("dcoupling ") + dcoupling::version_string);
  Action action;
  add_verbs(app, action);
  if (unknown_verb(app, argc, argv)) return kBadInput;
  try {
    app.parse(argc, argv);
    apply_quiet(app);
  } catch (const CLI::ParseError& e) {
    // Under mpirun/srun every rank parses the same line: rank 0 alone reports, and its exit code is the
    // job's.
    if (launcher_rank() > 0) return kOk;
    if (e.get_exit_code() != 0 && wants_check_json(argc, argv)) {
      print_check_json_option_error(argc, argv, e.what());
      return finish_stdout(kBadInput);
    }
    const int code = app.exit(e);
    return finish_stdout(code == 0 ? kOk : kBadInput);
  }
  // Only the verbs the table marks share work among ranks (sweep, reproduce); any other would run
  // once per rank into the same files, so rank 0 runs it alone.
  const Verb* verb = chosen_verb(app);
  if (const int rank = launcher_rank(); rank >= 0 && !(verb && verb->shares_mpi_ranks)) {
    if (rank > 0) return kOk;
    std::cerr << "warning: only " << mpi_verb_names() << " use MPI ranks; rank 0 runs "
              << (verb ? std::string(verb->name) : std::string("dcoupling")) << " alone\n";
  }
  int code = kFailure;
  try {
    code = action ? action() : kBadInput;
  } catch (const dcoupling::io::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    code = kBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << e.what() << "\n";
    code = kBadInput;
  } catch (const std::exception& e) {
    dcoupling::io::finish_process(kFailure);  // a write to a closed pipe: exit 141, no message
    std::cerr << "error: " << e.what() << "\n";
    code = kFailure;
  }
  // After SIGINT/SIGTERM/SIGHUP/SIGPIPE, 128 + signal whichever thread ends the process.
  return dcoupling::io::finish_process(finish_stdout(code));
}
