#include "tools/cli/cmd_bench_contend.h"

#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <vector>

namespace mmism::cli {

namespace {

// Between fork and exec only async-signal-safe calls: everything is prepared before the fork.
[[noreturn]] void spin_on_last_core() {
  const int cpus = std::max(1, int(std::thread::hardware_concurrency()));
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpus - 1, &set);
  sched_setaffinity(0, sizeof set, &set);
  for (volatile unsigned long i = 0;; i = i + 1) {
  }
}

}  // namespace

Competitor::Competitor(const std::string& kind, const std::string& weights, const std::string& tasks,
                       int threads, bool fixed_threads) {
  if (kind != "busy" && kind != "twin") throw std::runtime_error("--contend: '" + kind + "' is not busy or twin");
  std::vector<std::string> args = {"/proc/self/exe", "bench", "--competitor", "--weights", weights,
                                   "--threads", std::to_string(threads)};
  if (!tasks.empty()) args.insert(args.end(), {"--tasks", tasks});
  if (fixed_threads) args.push_back("--fixed-threads");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  int ready[2] = {-1, -1};
  if (kind == "twin" && ::pipe(ready) != 0)
    throw std::runtime_error(std::string("--contend twin: pipe: ") + std::strerror(errno));
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error(std::string("--contend: fork: ") + std::strerror(errno));
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlives a bench that dies
    if (kind == "busy") spin_on_last_core();
    ::dup2(ready[1], 1);
    ::close(ready[0]);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  if (kind == "busy") return;
  ::close(ready[1]);
  // The twin says "ready" after its first frame: from then on it competes.
  std::string line;
  char c;
  while (line.find('\n') == std::string::npos) {
    const ssize_t n = ::read(ready[0], &c, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    line += c;
  }
  ::close(ready[0]);
  if (line != "ready\n") {
    stop();
    throw std::runtime_error("--contend twin: the second mmism bench exited before its first frame");
  }
}

Competitor::~Competitor() { stop(); }

void Competitor::stop() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
}

}  // namespace mmism::cli
