#pragma once
// The message passing a distributed sweep needs, behind an interface so that the sweep
// driver (apps/commands/sweep_ranks.cpp) knows nothing of MPI. Implemented over MPI in
// mpi_cluster.cpp; no_mpi_cluster.cpp stands in when the build has no MPI.
#include <memory>
#include <optional>
#include <string>

namespace dcoupling::cli {

struct ClusterMessage {
  int source = -1;
  int tag = 0;
  std::string bytes;
};

class Cluster {
 public:
  virtual ~Cluster() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// Ranks on this rank's node (this one included).
  virtual int local_size() const = 0;
  /// Whether several threads may call in (one at a time); else only the thread that joined.
  virtual bool serialized_threads() const = 0;
  /// Rank 0's `bytes` on every rank (collective).
  virtual std::string broadcast(const std::string& bytes) = 0;
  virtual void send(int to, int tag, const std::string& bytes) = 0;
  /// A waiting message from any rank, or nothing (does not wait).
  virtual std::optional<ClusterMessage> try_receive() = 0;
  /// The next message from `from`; waits, sleeping between polls rather than spinning a core.
  virtual ClusterMessage receive(int from) = 0;
  /// Marks whether every rank is at an agreed point of the protocol: the destructor then
  /// finalises; otherwise (a rank left mid-protocol by an exception) it aborts the job, since
  /// the others would wait for it for ever.
  virtual void set_orderly(bool orderly) = 0;
};

/// Rank an MPI launcher (mpirun, srun) put in the environment; -1 when there is none.
int launcher_rank();
/// Whether this build can join an MPI job.
bool mpi_built();
/// Joins the MPI job this process was launched in (MPI_Init_thread). Only when
/// launcher_rank() >= 0 and mpi_built(): without a launcher MPI is never initialised, so a
/// plain `dcoupling sweep` starts as fast as ever. Throws std::runtime_error.
std::unique_ptr<Cluster> join_cluster();

}  // namespace dcoupling::cli
