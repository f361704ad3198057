#pragma once
// Each command group registers its subcommands on the root app; main() wires them all.
// A command reports failure by throwing casg::Error; main() prints it on one line.
#include <CLI/CLI.hpp>

namespace casg::cli {

void add_devices_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_motion_commands(CLI::App& app);
void add_render_command(CLI::App& app);

}  // namespace casg::cli
