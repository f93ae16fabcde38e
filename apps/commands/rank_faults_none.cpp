// The program's rank_faults.hpp: nothing happens after a worker's range.
#include "rank_faults.hpp"

namespace dcoupling::cli {

void after_worker_range(int) {}

}  // namespace dcoupling::cli
