// casg: conditional autoregressive co-speech gesture generation on Vulkan compute.
#include <cstdio>
#include <exception>
#include <new>
#include <string>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "apps/casg/commands.hpp"
#include "core/error.hpp"
#include "core/version.hpp"
#include "dist/ranks.hpp"
#include "io/run_files.hpp"

// The CPU backend allocates its tensors afresh for every forward and backward, the same sizes
// each step, many above glibc's mmap threshold (32 MiB at most). Served by mmap, each would come
// back as fresh pages, page-faulted in one by one (a second of a casg-base training step);
// kept in the heap and never trimmed, the next step reuses them.
void keep_freed_memory() {
#ifdef __GLIBC__
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);
#endif
}

// One line on stderr and a non-zero exit; under mpirun the whole job ends with it, so that the
// other ranks do not wait for this one.
int report(const std::string& message) {
  casg::dist::Ranks& ranks = casg::dist::Ranks::world();
  if (!ranks.single()) ranks.abort(message);
  std::fprintf(stderr, "casg: error: %s\n", message.c_str());
  return 1;
}

int main(int argc, char** argv) {
  keep_freed_memory();
  casg::io::open_run();  // this process is one run: its inputs and outputs (io/run_files.hpp)
  const casg::dist::Session mpi(argc, argv);
  // Only training divides its work between ranks; any other command would run N times over the
  // same files.
  if (!casg::dist::Ranks::world().single() && (argc < 2 || std::string(argv[1]) != "train"))
    return report(
        "only `casg train` runs on several MPI ranks (start other commands without mpirun)");
  CLI::App app{"casg: speech in, gesturing skeleton (BVH) out, on Vulkan compute"};
  app.require_subcommand(1);
  // Every option's default in every --help; subcommands inherit this when they are added.
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("casg ") + casg::version());
  casg::cli::add_devices_command(app);
  casg::cli::add_tune_command(app);
  casg::cli::add_bench_command(app);
  casg::cli::add_motion_commands(app);
  casg::cli::add_render_command(app);
  casg::cli::add_convert_command(app);
  casg::cli::add_features_commands(app);
  casg::cli::add_tokenize_command(app);
  casg::cli::add_init_command(app);
  casg::cli::add_generate_command(app);
  casg::cli::add_say_command(app);
  casg::cli::add_quantize_command(app);
  casg::cli::add_data_command(app);
  casg::cli::add_train_command(app);
  casg::cli::add_plot_command(app);
  casg::cli::add_eval_command(app);
  // After the commands: a subcommand copies its parent's footer when it is added, and the
  // environment belongs to the top-level help only.
  app.footer(casg::cli::environment_help());
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end the parse too (exit 0), printed by CLI11; a command line casg
    // refuses (an option out of its range, a missing or unknown one) is one line like any error.
    if (e.get_exit_code() == 0) return app.exit(e);
    const bool no_command = app.get_subcommands().empty();
    return report(e.what() + std::string(no_command ? " (casg --help lists the commands)" : ""));
  } catch (const std::bad_alloc&) {
    return report("out of memory (an input or option asks for more than this machine has)");
  } catch (const std::exception& e) {
    return report(e.what());
  }
  return 0;
}
