// Built without MPI (DCOUPLING_MPI=OFF or no OpenMPI found).
#include <stdexcept>

#include "cluster.hpp"

namespace dcoupling::cli {

bool mpi_built() { return false; }

std::unique_ptr<Cluster> join_cluster() {
  throw std::runtime_error(
      "this dcoupling was built without MPI (configure with -DDCOUPLING_MPI=ON and OpenMPI "
      "installed), so it cannot join an mpirun/srun job; run it without a launcher");
}

}  // namespace dcoupling::cli
