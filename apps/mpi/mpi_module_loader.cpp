// Built with MPI: the transport is the module libdcoupling_mpi.so (mpi_cluster.cpp), loaded
// only when a verb joins an mpirun/srun job. Linking OpenMPI into the program made every
// start load its libraries (about 4.5 ms of a 50 ms run; docs/performance.md).
#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "cluster.hpp"

namespace dcoupling::cli {

bool mpi_built() { return true; }

std::unique_ptr<Cluster> join_cluster() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path program = fs::read_symlink("/proc/self/exe", ec);
  const fs::path folder = ec ? fs::path(".") : program.parent_path();
  // Beside the program (the build tree), then where `cmake --install` puts it.
  const std::vector<fs::path> candidates = {folder / "libdcoupling_mpi.so",
                                            folder / DCOUPLING_MPI_MODULE_DIR / "libdcoupling_mpi.so"};
  std::string tried;
  for (const fs::path& path : candidates) {
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.lexically_normal().string();
      continue;
    }
    // RTLD_GLOBAL: OpenMPI's own components, which it loads in MPI_Init, need its symbols.
    void* module = ::dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (!module)
      throw std::runtime_error("cannot load the MPI transport " + path.string() + ": " + ::dlerror());
    using Join = Cluster* (*)(std::string*);
    const auto join = reinterpret_cast<Join>(::dlsym(module, "dcoupling_join_mpi_cluster"));
    if (!join) throw std::runtime_error(path.string() + ": not dcoupling's MPI transport (no entry point)");
    std::string error;
    Cluster* cluster = join(&error);  // the module stays loaded: MPI_Finalize runs in its code
    if (!cluster) throw std::runtime_error(error);
    return std::unique_ptr<Cluster>(cluster);
  }
  throw std::runtime_error(
      "cannot join the MPI job: the MPI transport libdcoupling_mpi.so is not installed (looked "
      "for " +
      tried + ")");
}

}  // namespace dcoupling::cli
