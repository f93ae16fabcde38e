#include "program_module.hpp"

#include <dlfcn.h>

#include <filesystem>
#include <stdexcept>
#include <vector>

namespace dcoupling::cli {

void* program_module_entry(const std::string& file, const char* entry, const std::string& what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path program = fs::read_symlink("/proc/self/exe", ec);
  const fs::path folder = ec ? fs::path(".") : program.parent_path();
  const std::vector<fs::path> candidates = {folder / file, folder / DCOUPLING_MODULE_DIR / file};
  std::string tried;
  for (const fs::path& path : candidates) {
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.lexically_normal().string();
      continue;
    }
    void* module = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);  // stays loaded until exit
    if (!module) throw std::runtime_error("cannot load the " + what + " " + path.string() + ": " + ::dlerror());
    void* symbol = ::dlsym(module, entry);
    if (!symbol) throw std::runtime_error(path.string() + ": not dcoupling's " + what + " (no entry point)");
    return symbol;
  }
  throw std::runtime_error("the " + what + " " + file + " is not installed (looked for " + tried + ")");
}

}  // namespace dcoupling::cli
