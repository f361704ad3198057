#pragma once
// Each command group registers its subcommands on the root app; main() wires them all.
// A command reports failure by throwing casg::Error; main() prints it on one line.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace casg::cli {

// -t/--threads N on a command that computes on the CPU backend (kernels/parallel.hpp's pool).
void add_threads_option(CLI::App& cmd);

// The CASG_* variables the code reads, one line each in `casg --help` (environment.cpp).
struct EnvironmentVariable {
  const char* name;
  const char* values;
  const char* effect;
};
const std::vector<EnvironmentVariable>& environment_variables();
std::string environment_help();

void add_devices_command(CLI::App& app);
void add_tune_command(CLI::App& app);  // `casg tune` (kernels/tuner.hpp)
void add_bench_command(CLI::App& app);
void add_motion_commands(CLI::App& app);
void add_render_command(CLI::App& app);
void add_convert_command(CLI::App& app);  // `casg convert --to glb`

void add_features_commands(CLI::App& app);
void add_tokenize_command(CLI::App& app);
void add_bench_audio_command(CLI::App& bench);   // `casg bench audio`, called by add_bench_command
void add_bench_motion_command(CLI::App& bench);  // `casg bench motion`, called by add_bench_command
void add_bench_wavlm_command(CLI::App& bench);   // `casg bench wavlm`, called by add_bench_command
void add_init_command(CLI::App& app);      // `casg init` (model/ directory with seeded weights)
void add_generate_command(CLI::App& app);  // `casg generate`
void add_say_command(CLI::App& app);       // `casg say` (tts/espeak.hpp)
void add_quantize_command(CLI::App& app);  // `casg quantize` (model/quantize.hpp)
void add_bench_generate_command(
    CLI::App& bench);  // `casg bench generate`, called by add_bench_command
void add_bench_train_command(CLI::App& bench);  // `casg bench train`, called by add_bench_command
void add_bench_eval_command(CLI::App& bench);   // `casg bench eval`, called by add_bench_command

void add_data_command(CLI::App& app);   // `casg data prepare`
void add_train_command(CLI::App& app);  // `casg train sem|gen`
void add_plot_command(CLI::App& app);   // `casg plot`

void add_eval_command(CLI::App& app);  // `casg eval` (gesture metrics, eval frechet, ...)
void add_eval_train_extractor_command(CLI::App& eval);  // `casg eval train-extractor`
void add_eval_sem_command(CLI::App& eval);              // `casg eval sem`
double unit_to_cm(const std::string& unit);  // an eval command's --unit cm|m|mm, in centimetres

}  // namespace casg::cli
