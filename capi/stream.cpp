// Streams: StreamGenerator behind push / finish, with the frames it makes final queued for pull.
#include <algorithm>
#include <cstring>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "capi/handles.hpp"
#include "capi/options.hpp"
#include "capi/status.hpp"

using namespace casg;
using namespace casg::capi;

namespace {

// A stream that failed refuses every later call, with the first failure's message.
void require_not_failed(const casg_stream& s, const char* fn) {
  require(s.failed.empty(), CASG_ERROR_STATE,
          std::string(fn) + ": the stream failed before (" + s.failed + ")");
}

// Runs a step of the generator; a failure part-way leaves it in an unknown state, so the
// stream refuses everything after it.
template <class F>
void step(casg_stream* s, const char* fn, F&& f) {
  require_not_failed(*s, fn);
  try {
    const model::GeneratedMotion g = f();
    s->queued.insert(s->queued.end(), g.rows.begin(), g.rows.end());
  } catch (const std::exception& e) {
    s->failed = e.what();
    throw;
  }
}

}  // namespace

extern "C" {

casg_status casg_stream_begin(casg_context* ctx, const casg_options* options, casg_stream** out) {
  if (out) *out = nullptr;
  return guarded([&] {
    require_arg(ctx, "casg_stream_begin", "ctx");
    require_arg(out, "casg_stream_begin", "out");
    const std::shared_ptr<model::Session>& session = ctx->session;
    // StreamGenerator refuses these models too; checked here for the status and the file name.
    require(!session->config().has_wavlm(), CASG_ERROR_UNSUPPORTED,
            session->model().dir.string() +
                ": the model has a WavLM branch, which needs the whole clip: it cannot stream");
    require(
        !session->config().loudness_normalize, CASG_ERROR_UNSUPPORTED,
        session->model().dir.string() +
            ": the model normalises loudness over the whole clip (audio.loudness_normalize), which "
            "streaming cannot do");
    const model::GenerateOptions opt = generate_options(options, "casg_stream_begin");
    const auto style = load_style(*session, options ? options->style_bvh : nullptr);
    const Backend b = session->backend();
    std::optional<std::lock_guard<std::recursive_mutex>> lock;
    if (b == Backend::vulkan) lock.emplace(vulkan_lock());
    auto s = std::make_unique<casg_stream>(session, model::make_context(b));
    s->gen = std::make_unique<model::StreamGenerator>(s->ctx, session->packed(), opt, style.get());
    *out = s.release();
  });
}

casg_status casg_stream_push(casg_stream* stream, const float* samples, size_t n_samples) {
  return guarded([&] {
    require_arg(stream, "casg_stream_push", "stream");
    CallLock lock(stream->mutex, stream->ctx.backend());
    require(!stream->finished, CASG_ERROR_STATE, "casg_stream_push: the stream is finished");
    require_not_failed(*stream, "casg_stream_push");
    check_pcm(*stream->session, samples, n_samples, "casg_stream_push: samples", false);
    step(stream, "casg_stream_push", [&] { return stream->gen->push(samples, n_samples); });
    stream->samples += n_samples;
  });
}

casg_status casg_stream_push_batch(casg_stream* const* streams, const float* const* samples,
                                   const size_t* n_samples, size_t n_streams) {
  return guarded([&] {
    const char* fn = "casg_stream_push_batch";
    require(n_streams > 0, CASG_ERROR_INVALID_ARGUMENT, std::string(fn) + ": n_streams is 0");
    require_arg(streams, fn, "streams");
    require_arg(samples, fn, "samples");
    require_arg(n_samples, fn, "n_samples");
    std::vector<casg_stream*> order(streams, streams + n_streams);
    for (size_t i = 0; i < n_streams; ++i)
      require(order[i], CASG_ERROR_INVALID_ARGUMENT,
              std::string(fn) + ": streams[" + std::to_string(i) + "] is NULL");
    // Locked in address order, so two batches over the same streams cannot deadlock.
    std::sort(order.begin(), order.end());
    require(std::adjacent_find(order.begin(), order.end()) == order.end(),
            CASG_ERROR_INVALID_ARGUMENT, std::string(fn) + ": a stream is named twice");
    const Backend b = streams[0]->ctx.backend();
    std::vector<std::unique_lock<std::mutex>> locks;
    for (casg_stream* s : order) locks.emplace_back(s->mutex);
    std::optional<std::lock_guard<std::recursive_mutex>> vk;
    if (b == Backend::vulkan) vk.emplace(vulkan_lock());
    std::vector<model::StreamGenerator*> gens;
    std::vector<std::pair<const float*, size_t>> chunks;
    for (size_t i = 0; i < n_streams; ++i) {
      casg_stream* s = streams[i];
      const std::string what = std::string(fn) + ": streams[" + std::to_string(i) + "]";
      require(s->ctx.backend() == b, CASG_ERROR_INVALID_ARGUMENT,
              what + " is on another backend than streams[0]");
      require(!s->finished, CASG_ERROR_STATE, what + " is finished");
      require(s->failed.empty(), CASG_ERROR_STATE, what + " failed before (" + s->failed + ")");
      check_pcm(*s->session, samples[i], n_samples[i],
                std::string(fn) + ": samples[" + std::to_string(i) + "]", false);
      gens.push_back(s->gen.get());
      chunks.emplace_back(samples[i], n_samples[i]);
    }
    std::vector<model::GeneratedMotion> made;
    try {
      made = model::StreamGenerator::push_together(streams[0]->ctx, gens, chunks);
    } catch (const std::exception& e) {
      for (size_t i = 0; i < n_streams; ++i) streams[i]->failed = e.what();
      throw;
    }
    for (size_t i = 0; i < n_streams; ++i) {
      streams[i]->queued.insert(streams[i]->queued.end(), made[i].rows.begin(), made[i].rows.end());
      streams[i]->samples += n_samples[i];
    }
  });
}

casg_status casg_stream_finish(casg_stream* stream) {
  return guarded([&] {
    require_arg(stream, "casg_stream_finish", "stream");
    CallLock lock(stream->mutex, stream->ctx.backend());
    require(!stream->finished, CASG_ERROR_STATE,
            "casg_stream_finish: the stream is finished already");
    require_not_failed(*stream, "casg_stream_finish");
    // A finish that fails has ended the audio all the same: the stream stays failed, where a
    // push after it would otherwise be taken as the start of more audio.
    try {
      as_status(CASG_ERROR_BAD_AUDIO, [&] {
        model::check_audio_length(stream->samples, stream->session->config(),
                                  "casg_stream_finish: the stream");
      });
    } catch (const std::exception& e) {
      stream->failed = e.what();
      throw;
    }
    step(stream, "casg_stream_finish", [&] { return stream->gen->finish(); });
    stream->finished = true;
  });
}

casg_status casg_stream_pending(const casg_stream* stream, size_t* n_frames) {
  return guarded([&] {
    require_arg(stream, "casg_stream_pending", "stream");
    require_arg(n_frames, "casg_stream_pending", "n_frames");
    std::lock_guard<std::mutex> lock(stream->mutex);
    require_not_failed(*stream, "casg_stream_pending");
    *n_frames = stream->queued.size() / size_t(stream->session->config().prediction_dims());
  });
}

casg_status casg_stream_pull(casg_stream* stream, float* frames, size_t max_frames,
                             size_t* n_frames) {
  if (n_frames) *n_frames = 0;
  return guarded([&] {
    require_arg(stream, "casg_stream_pull", "stream");
    require_arg(n_frames, "casg_stream_pull", "n_frames");
    require(frames || max_frames == 0, CASG_ERROR_INVALID_ARGUMENT,
            "casg_stream_pull: frames is NULL");
    std::lock_guard<std::mutex> lock(stream->mutex);
    require_not_failed(*stream, "casg_stream_pull");
    const size_t D = size_t(stream->session->config().prediction_dims());
    const size_t n = std::min(max_frames, stream->queued.size() / D);
    if (n > 0) std::memcpy(frames, stream->queued.data(), n * D * sizeof(float));
    stream->queued.erase(stream->queued.begin(), stream->queued.begin() + std::ptrdiff_t(n * D));
    *n_frames = n;
  });
}

void casg_stream_free(casg_stream* stream) {
  guarded([&] {
    if (!stream) return;
    std::optional<std::lock_guard<std::recursive_mutex>> lock;
    if (stream->ctx.backend() == Backend::vulkan) lock.emplace(vulkan_lock());
    delete stream;
  });
}

}  // extern "C"
