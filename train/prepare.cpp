#include "train/prepare.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/error.hpp"
#include "io/output_dir.hpp"
#include "io/progress.hpp"
#include "kernels/parallel.hpp"
#include "motion/bvh.hpp"
#include "motion/normalization.hpp"
#include "train/cache.hpp"
#include "train/prepare_journal.hpp"
#include "train/prepare_take.hpp"
#include "train/takes.hpp"

namespace casg::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

PrepareReport prepare_cache(const PrepareOptions& options, const model::ModelConfig& model_in) {
  PrepareOptions opt = options;
  model::ModelConfig mc = model_in;
  mc.fps = opt.fps;
  PrepareReport rep;
  check_time_scales(opt.time_scales);
  // Refused (or its place found unwritable) before any work; the dataset is an input.
  io::OutputDir out(opt.out, kCacheDir, opt.overwrite,
                    {opt.data, opt.clip_dir, opt.wavlm_dir, opt.smplx_model},
                    io::OutputDir::Resumable{opt.resume});
  const fs::path& tmp = out.temp();
  // The models load (and fail) before anything is written.
  std::unique_ptr<TextEncoder> text;
  if (!opt.clip_dir.empty()) text = std::make_unique<TextEncoder>(opt.clip_dir, opt.clip_tokenizer);
  const int E = text ? int(text->dim) : 0;
  std::unique_ptr<WavlmEncoder> wavlm;
  if (!opt.wavlm_dir.empty()) wavlm = std::make_unique<WavlmEncoder>(opt, mc);
  const int Dw = wavlm ? wavlm->info.dim : 0;
  TakeList found = find_takes(opt, rep.errors);
  std::vector<Take>& takes = found.takes;
  const bool own_split = opt.val_seconds <= 0 && opt.val_every <= 0 && opt.val_fraction <= 0;
  if (!own_split)
    for (Take& t : takes) t.split.clear();  // an option given overrides the dataset's file
  // The default split: the dataset's own, else whole takes when there are enough of them, else
  // the end of every take (one take split by whole files would have no validation at all).
  if (own_split && found.split.empty()) {
    if (takes.size() >= size_t(kDefaultValEvery))
      opt.val_every = kDefaultValEvery;
    else
      opt.val_fraction = kDefaultValFraction;
  }
  std::optional<motion::SmplxModel> smplx;
  if (found.layout == "beat2") smplx.emplace(opt.smplx_model);  // fails before any take is read
  // BEAT's per-frame annotations (semantic score, emotion) in every clip of a BEAT cache.
  const int L = found.layout == "beat" ? kLabelColumns : 0;
  char split[200];
  if (own_split && !found.split.empty())
    std::snprintf(split, sizeof split, "%s (%d test/additional take(s) left out)",
                  found.split.c_str(), found.left_out);
  else if (opt.val_seconds > 0)
    std::snprintf(split, sizeof split, "the last %g s of every take", opt.val_seconds);
  else if (opt.val_every > 0)
    std::snprintf(split, sizeof split, "every take whose index is %d mod %d", opt.val_every - 1,
                  opt.val_every);
  else
    std::snprintf(split, sizeof split, "the last %g %% of every take", 100 * opt.val_fraction);
  rep.split = split;
  rep.skipped = int(rep.errors.size());
  fs::create_directories(tmp / "clips");
  check(fs::is_directory(tmp / "clips"), tmp.string() + ": cannot create the cache folder");

  std::optional<motion::Skeleton> skeleton;
  std::optional<motion::StatsAccumulator> acc_in, acc_out;
  json clips = json::array();
  int Dp = 0, Dpred = 0;
  const int F = mc.mel_features();
  int take_index = 0, seen = 0;
  std::optional<io::Progress>
      progress;  // every take, skipped ones too; the per-take lines above it
  if (opt.verbose)
    progress.emplace(io::ProgressOptions{
        .label = "data prepare", .total = int64_t(takes.size()), .unit = "takes"});
  const auto start_statistics = [&](int J) {
    acc_in.emplace(motion::FeatureLayout::encoder(J));
    acc_out.emplace(motion::FeatureLayout::prediction(J));
    Dp = motion::FeatureLayout::encoder(J).dims;
    Dpred = motion::FeatureLayout::prediction(J).dims;
  };
  const auto entered = [&](const json& clip) {  // a clip is in the index and counted
    clips.push_back(clip);
    rep.frames += clip.at("frames").get<int64_t>();
    ++rep.clips;
  };
  const auto skipped = [&](const std::string& why) {
    rep.errors.push_back(why + " (skipped)");
    ++rep.skipped;
    if (progress) progress->message("data: " + why + " (skipped)");
  };

  // The journal of this preparation (train/prepare_journal.hpp): what a resumed one finished
  // enters the cache again from its files, in the same order, so the result is the same bytes.
  json header = {{"casg_prepare_journal", 1},
                 {"fps", opt.fps},
                 {"mirror", opt.mirror},
                 {"time_scales", opt.time_scales},
                 {"split", rep.split},
                 {"clip", opt.clip_dir.string()},
                 {"clip_tokenizer", opt.clip_tokenizer.string()},
                 {"text", {opt.text_window, opt.text_stride}},
                 {"wavlm", {opt.wavlm_dir.string(), opt.wavlm_layer, opt.wavlm_on_cpu}},
                 {"layout", found.layout},
                 {"smplx_model", opt.smplx_model.string()},
                 {"speakers", opt.speakers},
                 {"audio", json::array({mc.sample_rate})}};
  visit_audio_settings([&](const char*, const auto& v) { header["audio"].push_back(v); }, mc);
  for (const Take& t : takes) header["takes"].push_back(t.motion.string());
  PrepareJournal journal(tmp, header, out.resumed());
  out.keep_partial();
  for (const PrepareJournal::Entry& e : journal.entries()) {
    check(e.take == size_t(seen) && e.take < takes.size() &&
              e.motion == takes[e.take].motion.string(),
          tmp.string() + ": its journal does not follow the takes: remove it to start again");
    if (!e.error.empty()) {
      skipped(e.error);
    } else {
      if (!skeleton) {
        skeleton = motion::read_bvh(tmp / "skeleton.bvh").skeleton;
        start_statistics(skeleton->size());
      }
      for (const json& c : e.clips) {
        const int64_t frames = c.at("frames").get<int64_t>(),
                      val_from = c.at("val_from").get<int64_t>();
        if (val_from >= kMinTakeFrames) {
          const std::string base = (tmp / "clips" / c.at("name").get<std::string>()).string();
          acc_in->add(load_rows(base + ".pose.npy", frames, Dp).data(), int(val_from));
          acc_out->add(load_rows(base + ".pred.npy", frames, Dpred).data(), int(val_from));
        }
        entered(c);
      }
      ++rep.takes;
      ++take_index;
    }
    ++seen;
    if (progress) progress->update(seen, std::to_string(rep.clips) + " clips (resumed)");
  }
  // A take decoded with its copies made: the heavy part, which runs on the CPU threads a batch
  // of takes at a time (with CLIP or WavLM, whose contexts one thread uses, a take at a time).
  struct Prepared {
    DecodedTake d;
    std::vector<CacheClip> clips;
  };
  const auto prepare = [&](const Take& t, int index) {
    Prepared p;
    p.d = decode_take(t, index, opt, mc, wavlm.get(), smplx ? &*smplx : nullptr, L > 0);
    for (double speed : opt.time_scales)
      for (CacheClip& c : copies_at_speed(p.d, speed, opt, mc, text.get(), F, Dw))
        p.clips.push_back(std::move(c));
    return p;
  };
  // Then the takes enter the cache in order, one at a time, so it is the same whatever the
  // thread count. A take's index (its clips' names, the every-n-th split) counts the takes
  // before it that made it in: one decoded before an earlier take of its batch failed is
  // decoded again with the index it then has.
  const size_t lanes = text || wavlm ? 1 : size_t(cpu_threads());
  for (size_t first = size_t(seen); first < takes.size(); first += lanes) {
    const size_t n = std::min(lanes, takes.size() - first);
    std::vector<std::optional<Prepared>> batch(n);
    std::vector<std::string> failed(n);
    parallel_for(int64_t(n), [&](int64_t i) {
      try {
        batch[size_t(i)] = prepare(takes[first + size_t(i)], take_index + int(i));
      } catch (const std::exception& e) {
        failed[size_t(i)] = e.what();
      }
    });
    for (size_t i = 0; i < n; ++i) {
      const Take& t = takes[first + i];
      try {
        if (!failed[i].empty()) fail(failed[i]);
        if (batch[i]->d.index != take_index) batch[i] = prepare(t, take_index);
        const DecodedTake& d = batch[i]->d;
        const motion::Skeleton& sk = d.motion.skeleton;
        if (!skeleton) {
          motion::write_bvh(tmp / "skeleton.bvh", d.motion, 6);  // the first take's, frames and all
          skeleton = sk;
          start_statistics(sk.size());
        } else {
          bool same = skeleton->size() == sk.size();
          for (int j = 0; same && j < sk.size(); ++j)
            same = skeleton->joints[j].name == sk.joints[j].name;
          check(same, t.motion.string() + ": another skeleton than the first take's");
        }
        // The take's copies all made: only now do they enter the cache and its statistics.
        PrepareJournal::Entry entry{first + i, t.motion.string(), json::array(),
                                    "",        d.frames,          int64_t(d.words.size())};
        for (const CacheClip& c : batch[i]->clips) {
          if (c.val_from >= kMinTakeFrames) {  // statistics from the training part only
            acc_in->add(c.pose.data(), int(c.val_from));
            acc_out->add(c.pred.data(), int(c.val_from));
          }
          write_clip(tmp / "clips", c, Dp, Dpred, F, E, Dw, L);
          entry.clips.push_back(cache_clip_entry(c, E));
        }
        journal.append(entry);
        for (const json& c : entry.clips) entered(c);
        ++rep.takes;
        ++take_index;
        if (progress)
          progress->message(
              "data: " + t.motion.string() + ": " + std::to_string(d.frames) + " frames" +
              (d.words.empty() ? "" : ", " + std::to_string(d.words.size()) + " words"));
      } catch (const std::exception& e) {
        skipped(e.what());
        journal.append({first + i, t.motion.string(), nullptr, e.what(), 0, 0});
      }
      batch[i].reset();  // a batch's takes leave memory as they enter the cache
      ++seen;
      if (progress) progress->update(seen, std::to_string(rep.clips) + " clips");
    }
  }
  if (progress) progress->finish(seen, std::to_string(rep.clips) + " clips");
  // Past here a failure is the dataset's, which resuming would meet again.
  if (rep.takes == 0 || acc_in->count() == 0) out.keep_partial(false);
  if (rep.takes == 0) {
    // One line, but with the first reason: --quiet must not hide why every take was refused.
    fail(opt.data.string() + ": no usable take (" +
         (found.layout == "beat2" ? "smplxflame_30 .npz + wave16k .wav" : ".bvh + .wav pair") +
         ") found; " + std::to_string(rep.skipped) + " file(s) skipped" +
         (rep.errors.empty() ? std::string() : " (first: " + rep.errors.front() + ")"));
  }

  if (acc_in->count() == 0) {
    fail(opt.data.string() + ": no training frames (every take is validation)");
  }
  motion::save_stats(tmp / "stats_input.json", acc_in->finish(motion::StdMode::Grouped, 1e-5));
  motion::save_stats(tmp / "stats_output.json",
                     acc_out->finish(motion::StdMode::PerDimension, 1e-5));
  Cache head;
  head.fps = opt.fps;
  head.sample_rate = mc.sample_rate;
  visit_audio_settings([](const char*, auto& to, const auto& from) { to = from; }, head, mc);
  head.joints = skeleton->size();
  head.Dp = Dp;
  head.Dpred = Dpred;
  head.F = F;
  head.text_dim = E;
  head.text_window = opt.text_window;
  head.text_stride = opt.text_stride;
  if (wavlm) head.wavlm = wavlm->info;
  head.labels = L;
  write_cache_index(tmp, head, opt.clip_dir.string(), clips, rep.errors, rep.split);
  journal.remove();
  out.commit();  // replaces an old cache only now that the new one is whole
  return rep;
}

}  // namespace casg::train
