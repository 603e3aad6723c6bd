// Links the installed core and calls into it; exits non-zero if anything is off.
#include <cstdio>

#include "holoscene/core/build_info.hpp"
#include "holoscene/core/threads.hpp"

int main() {
  holoscene::set_num_threads(1);
  int failures = 0;
  for (const auto& d : holoscene::probe_dependencies()) {
    std::printf("%-9s %-10s %s %s\n", d.name.c_str(), d.version.c_str(), d.call_ok ? "ok  " : "FAIL", d.detail.c_str());
    failures += d.call_ok ? 0 : 1;
  }
  std::printf("holoscene %s, threads %d\n", holoscene::version().c_str(), holoscene::get_num_threads());
  return failures == 0 && holoscene::get_num_threads() == 1 ? 0 : 1;
}
