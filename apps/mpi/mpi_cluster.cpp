// Cluster over MPI (OpenMPI from Debian), built as a module the program loads when it joins a
// job. Only the C API: the C++ bindings are gone.
#define OMPI_SKIP_MPICXX 1  // no C++ bindings
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "cluster.hpp"

namespace dcoupling::cli {
namespace {

void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw std::runtime_error(std::string("MPI: ") + what + ": " +
                           std::string(text, static_cast<std::size_t>(length)));
}

// Polling sleeps, doubling from the first to the longest while nothing comes: a reply a
// worker waits for comes within microseconds, and a long wait costs next to nothing on a
// shared core.
constexpr std::chrono::microseconds kFirstPoll{50}, kLongestPoll{1000};

class MpiCluster final : public Cluster {
 public:
  MpiCluster() {
    int provided = MPI_THREAD_SINGLE;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
    serialized_ = provided >= MPI_THREAD_SERIALIZED;
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
    check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
    MPI_Comm node;
    check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node),
          "node communicator");
    check(MPI_Comm_size(node, &local_size_), "MPI_Comm_size");
    MPI_Comm_free(&node);
  }
  ~MpiCluster() override {
    if (orderly_)
      MPI_Finalize();
    else
      MPI_Abort(MPI_COMM_WORLD, 1);
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int local_size() const override { return local_size_; }
  bool serialized_threads() const override { return serialized_; }

  std::string broadcast(const std::string& bytes) override {
    unsigned long long length = bytes.size();
    check(MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD), "MPI_Bcast");
    std::string out = rank_ == 0 ? bytes : std::string(length, '\0');
    if (length > 0)
      check(MPI_Bcast(out.data(), static_cast<int>(length), MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast");
    return out;
  }

  void send(int to, int tag, const std::string& bytes) override {
    check(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD),
          "MPI_Send");
  }

  std::optional<ClusterMessage> try_receive() override { return probe(MPI_ANY_SOURCE); }

  ClusterMessage receive(int from) override {
    for (auto poll = kFirstPoll;; poll = std::min(poll * 2, kLongestPoll)) {
      if (auto m = probe(from)) return std::move(*m);
      std::this_thread::sleep_for(poll);
    }
  }

  void set_orderly(bool orderly) override { orderly_ = orderly; }

 private:
  std::optional<ClusterMessage> probe(int from) {
    int flag = 0;
    MPI_Status status;
    check(MPI_Iprobe(from, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
    if (!flag) return std::nullopt;
    int count = 0;
    check(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
    ClusterMessage m{status.MPI_SOURCE, status.MPI_TAG, std::string(static_cast<std::size_t>(count), '\0')};
    check(MPI_Recv(m.bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
                   MPI_STATUS_IGNORE),
          "MPI_Recv");
    return m;
  }

  int rank_ = 0, size_ = 1, local_size_ = 1;
  bool serialized_ = false, orderly_ = false;
};

}  // namespace
}  // namespace dcoupling::cli

// The module's one entry (libdcoupling_mpi.so, loaded by mpi_module_loader.cpp only under a
// launcher, so that the program does not load OpenMPI's libraries on every start): a joined
// cluster, or null with the reason in `error`.
extern "C" __attribute__((visibility("default"))) dcoupling::cli::Cluster* dcoupling_join_mpi_cluster(
    std::string* error) {
  try {
    return new dcoupling::cli::MpiCluster();
  } catch (const std::exception& e) {
    *error = e.what();
  }
  return nullptr;
}
