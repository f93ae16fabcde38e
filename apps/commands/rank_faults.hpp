#pragma once
// A seam for the MPI tests: every rank (rank 0 on its own worker threads too) calls
// after_worker_range after each range of trials it finished. The program links rank_faults_none.cpp (it does nothing); tests/mpi builds the
// same program again with tests/mpi/fault_injection/rank_faults.cpp, which fails a rank on
// request, so the shipped binary holds no test hook.
namespace dcoupling::cli {

void after_worker_range(int rank);

}  // namespace dcoupling::cli
