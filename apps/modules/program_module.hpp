#pragma once
// Optional parts of the program that need large libraries (the survey's Ceres, live's Cyclone
// DDS) are modules loaded by the verb that uses them, so no other start loads those libraries.
#include <string>

namespace dcoupling::cli {

/// dlopen()s `file` from beside the program (a build tree), else from <libdir>/dcoupling (where
/// `cmake --install` puts it), and returns dlsym(entry). Throws std::runtime_error naming `what`
/// and the paths tried when the module is missing, and the loader's reason when it fails.
void* program_module_entry(const std::string& file, const char* entry, const std::string& what);

}  // namespace dcoupling::cli
