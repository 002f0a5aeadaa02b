// fluctus: the command-line driver. Parses the command line, builds a
// Simulation from a deck, runs it, and turns errors into one clear line and an
// exit code (0 success, 1 a fault during the run, 2 a bad deck or bad usage).
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "fluctus/core/comm.hpp"
#include "fluctus/core/config.hpp"
#include "fluctus/core/error.hpp"
#include "fluctus/core/version.hpp"
#include "fluctus/sim/simulation.hpp"

namespace {

constexpr const char* kUsage = R"(usage:
  fluctus run DECK [--set key.path=value]... [--restart CHECKPOINT]
  fluctus check DECK [--set key.path=value]...
  fluctus keys
  fluctus --version
  fluctus --help

commands:
  run      validate DECK, then run it (under mpirun for several ranks)
  check    validate DECK and print the resolved deck (defaults filled in); run nothing
  keys     print every deck key fluctus knows, as a Markdown reference

options:
  --set key.path=value   override a deck value (TOML syntax: 8, 1.5, true, [8, 8, 1], "text")
  --restart FILE         continue from a checkpoint written by a run of the same deck

exit codes: 0 success, 1 a fault during the run, 2 a bad deck or bad usage
)";

struct Args {
  std::string command, deck, restart;
  std::vector<std::string> sets;
};

Args parse(int argc, char** argv) {
  Args a;
  std::vector<std::string> v(argv + 1, argv + argc);
  if (v.empty()) throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", "no command given (try fluctus --help)");
  a.command = v[0];
  for (std::size_t i = 1; i < v.size(); ++i) {
    const std::string& s = v[i];
    auto value = [&](const char* opt) -> std::string {
      if (i + 1 >= v.size()) throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", std::string(opt) + " needs a value");
      return v[++i];
    };
    if (s == "--set") {
      a.sets.push_back(value("--set"));
    } else if (s.rfind("--set=", 0) == 0) {
      a.sets.push_back(s.substr(6));
    } else if (s == "--restart") {
      a.restart = value("--restart");
    } else if (!s.empty() && s[0] == '-') {
      throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", "unknown option '" + s + "' (try fluctus --help)");
    } else if (a.deck.empty()) {
      a.deck = s;
    } else {
      throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", "unexpected argument '" + s + "'");
    }
  }
  const bool needs_deck = a.command == "run" || a.command == "check";
  if (needs_deck && a.deck.empty())
    throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", a.command + " needs a DECK (try fluctus --help)");
  if (!needs_deck && (!a.deck.empty() || !a.sets.empty() || !a.restart.empty()))
    throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", a.command + " takes no deck or options");
  if (a.command == "check" && !a.restart.empty())
    throw fluctus::Error(fluctus::ErrorKind::kConfig, "fluctus", "check takes no --restart");
  return a;
}

fluctus::core::Config load(const Args& a) {
  fluctus::core::Config deck = fluctus::core::Config::from_file(a.deck);
  for (const auto& s : a.sets) deck.set(s);
  return deck;
}

int run(const Args& a, fluctus::core::Comm world) {
  using namespace fluctus;
  if (a.command == "--version" || a.command == "version") {
    if (world.is_root()) std::cout << "fluctus " << kVersion << " (git " << kGitCommit << ")\n";
    return 0;
  }
  if (a.command == "--help" || a.command == "-h" || a.command == "help") {
    if (world.is_root()) std::cout << kUsage;
    return 0;
  }
  if (a.command == "keys") {
    if (world.is_root()) std::cout << sim::schema_markdown(sim::full_schema(sim::builtin_registry()));
    return 0;
  }
  if (a.command == "check") {
    sim::Simulation s(load(a), world);
    if (world.is_root())
      std::cout << "# " << a.deck << ": valid for " << world.size() << " rank(s); resolved deck:\n"
                << s.deck().resolved_toml();
    return 0;
  }
  if (a.command == "run") {
    sim::Simulation s(load(a), world);
    if (!a.restart.empty()) s.restart(a.restart);
    s.run();
    if (world.is_root()) std::cout << "fluctus: output in " << s.params().output_dir << "\n";
    return 0;
  }
  throw Error(ErrorKind::kConfig, "fluctus", "unknown command '" + a.command + "' (try fluctus --help)");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fluctus;
  core::MpiSession mpi(&argc, &argv);
  const core::Comm world = core::Comm::world();
  int code = 0;
  std::exception_ptr failure;
  try {
    code = run(parse(argc, argv), world);
  } catch (...) {
    failure = std::current_exception();
  }
  // Every rank ends here, having failed or not: one last agreement tells every
  // rank whether any failed. An error thrown on every rank together (the
  // library's agreement points, Comm::agree) is reported once, by rank 0, and
  // every rank returns its exit code.
  try {
    world.settle(failure);
    return code;
  } catch (const Error& e) {
    if (e.collective()) {
      if (world.is_root()) std::cerr << "fluctus: error: " << e.what() << '\n';
      return exit_code(e.kind());
    }
    // This rank failed and some other rank did not come to an agreement: it
    // waits for this one in a collective call that will never complete.
    std::cerr << "fluctus: error on rank " << world.rank() << ": " << e.what()
              << " (the other ranks are stuck waiting for this one; stopping the job)\n";
#if FLUCTUS_HAVE_MPI
    // The one place a rank that failed alone stops the others.
    if (world.size() > 1) MPI_Abort(MPI_COMM_WORLD, exit_code(e.kind()));
#endif
    return exit_code(e.kind());
  }
}
