// train::run_training stops a diverging run with one line and keeps the last good checkpoint:
// a non-finite loss, and non-finite weights about to be checkpointed (a NaN gradient's trace).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/error.hpp"
#include "train/checkpoint.hpp"
#include "train/trainer.hpp"

using namespace casg;
namespace fs = std::filesystem;

namespace {

// A stand-in stage: loss 1 / (iteration + 1) until `nan_loss_at` (NaN from there), its one
// weight finite until `nan_weight_at`.
class Diverging : public train::Trainer {
 public:
  Diverging(int64_t nan_loss_at, int64_t nan_weight_at)
      : nan_loss_at_(nan_loss_at), nan_weight_at_(nan_weight_at) {}
  const char* stage() const override { return "test"; }
  train::Terms step() override {
    ++iteration_;
    return {{"loss", iteration_ >= nan_loss_at_ ? NAN : 1.0 / double(iteration_ + 1)}};
  }
  train::Terms validate() override { return {{"loss", 1.0}}; }
  train::Checkpoint save_state() override {
    train::Checkpoint c;
    c.state = {{"iteration", iteration_}};
    c.tensors["w"] = {{1}, {iteration_ >= nan_weight_at_ ? NAN : float(iteration_)}};
    return c;
  }
  void load_state(const train::Checkpoint& c) override { iteration_ = c.state.at("iteration"); }
  void write_back(model::CasgModel&) override {}
  train::Terms probe(bool) override { return {}; }
  train::Trainable& trainable() override { throw Error("not used"); }

 private:
  int64_t nan_loss_at_, nan_weight_at_;
};

std::string run_error(train::Trainer& t, const train::LoopOptions& o) {
  try {
    train::run_training(t, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Loop, DivergenceStopsAndKeepsTheLastGoodCheckpoint) {
  const fs::path ckpt =
      fs::temp_directory_path() / ("casg_loop_" + std::to_string(::getpid()) + ".ckpt");
  train::LoopOptions o;
  o.iterations = 20;
  o.checkpoint = ckpt;
  o.checkpoint_every = 5;
  o.progress = false;
  Diverging loss(12, 1000);
  std::string msg = run_error(loss, o);
  EXPECT_NE(msg.find("test: training diverged at iteration 12 (loss term loss is not finite); the "
                     "last checkpoint, " +
                     ckpt.string() + ", is kept"),
            std::string::npos)
      << msg;
  EXPECT_EQ(train::load_checkpoint(ckpt).state.at("iteration"), 10);
  fs::remove(ckpt);
  Diverging weight(1000, 8);
  msg = run_error(weight, o);
  EXPECT_NE(msg.find("training diverged by iteration 10 ('w' is not finite)"), std::string::npos)
      << msg;
  EXPECT_EQ(train::load_checkpoint(ckpt).state.at("iteration"), 5);
  fs::remove(ckpt);
}

// Before its first checkpoint a diverged run claims none: "the last checkpoint ... is kept" would
// send the user to --resume from a file that does not exist.
TEST(Loop, DivergenceBeforeTheFirstCheckpointSaysNoneIsKept) {
  const fs::path ckpt =
      fs::temp_directory_path() / ("casg_loop_first_" + std::to_string(::getpid()) + ".ckpt");
  fs::remove(ckpt);
  train::LoopOptions o;
  o.iterations = 20;
  o.checkpoint = ckpt;
  o.checkpoint_every = 5;
  o.progress = false;
  Diverging loss(3, 1000);
  const std::string msg = run_error(loss, o);
  EXPECT_NE(msg.find("test: training diverged at iteration 3 (loss term loss is not finite); no "
                     "checkpoint was written yet"),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("is kept"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(ckpt));
}
