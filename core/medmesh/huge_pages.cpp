#include "medmesh/huge_pages.hpp"

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace medmesh {

void reexec_with_huge_page_malloc(char** argv) noexcept {
  constexpr const char* kTunable = "glibc.malloc.hugetlb=1";
  const char* wanted = std::getenv("MEDMESH_HUGE_PAGES");
  if (wanted && std::strcmp(wanted, "0") == 0) return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  // Any hugetlb setting already there is the operator's choice (and stops a second exec).
  if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
  try {
    const std::string before = tunables ? tunables : "";
    const std::string value = before.empty() ? std::string(kTunable) : before + ":" + kTunable;
    if (::setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
    ::execv("/proc/self/exe", argv);
    // The exec failed: leave the environment as it was for the children.
    if (tunables)
      ::setenv("GLIBC_TUNABLES", before.c_str(), 1);
    else
      ::unsetenv("GLIBC_TUNABLES");
  } catch (...) {  // std::string out of memory: run as we are
  }
}

}  // namespace medmesh
