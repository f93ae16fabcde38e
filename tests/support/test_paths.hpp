#pragma once
// The paths of the build a test binary runs against. Each binary gets them from one generated
// file (tests/CMakeLists.txt, dcoupling_test_paths), so no other test object holds an absolute
// path: a clone in another folder reuses them from ccache.

namespace dcoupling::testing {

/// The project's source folder (examples/, data/, docs/).
const char* test_source_dir();
/// The dcoupling program the tests run: the build's, or DCOUPLING_TEST_PROGRAM from the
/// environment when set (CI runs the CLI tests against the sanitizer build's program).
const char* test_program();
/// Where tests make their scratch folders.
const char* test_tmp_dir();
/// The man page the build wrote ("" when it wrote none).
const char* test_man_page();
/// mpiexec and the program with failing ranks (tests/mpi; "" in the other binaries).
const char* test_mpiexec();
const char* test_fault_program();

}  // namespace dcoupling::testing
