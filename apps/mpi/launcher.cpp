#include <algorithm>
#include <cstdlib>
#include <string>

#include "cluster.hpp"

namespace dcoupling::cli {

int launcher_rank() {
  // OpenMPI's mpirun, PMIx (srun --mpi=pmix), PMI-1/2 (srun --mpi=pmi2, MPICH's launchers).
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* value = std::getenv(name); value && *value) {
      try {
        return std::max(0, std::stoi(value));
      } catch (...) {
        return 0;
      }
    }
  return -1;
}

}  // namespace dcoupling::cli
