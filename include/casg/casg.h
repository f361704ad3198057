/* casg.h: the C API of casg, a co-speech gesture generator (speech audio in, skeleton motion out).
 *
 * Pure C (C99 and later, and C++): opaque handles, plain C types, no exception crosses it.
 * docs/CAPI.md walks through a program; the comments here are the reference.
 *
 *   casg_context  a loaded model on one backend (Vulkan device or CPU)
 *   casg_stream   one speech stream being generated as its audio arrives
 *
 * Errors: every function that can fail returns a casg_status (CASG_OK = 0) or NULL, and
 * casg_last_error() gives the calling thread's last message, one line naming the file or the
 * argument and what is wrong.
 *
 * Ownership: the caller owns every buffer it passes in (read during the call only) and every
 * frame buffer it passes to be filled. Memory casg returns (PCM from casg_decode_audio, BVH text)
 * is freed with casg_free_buffer(); handles with their own free function.
 *
 * Thread safety: every function may be called from any thread. Calls on one handle are serialised
 * by its own lock. A Vulkan process has one device (the runtime's singleton: queue, memory and
 * pipeline caches), so all Vulkan work, of every context and stream, is serialised by one
 * library-wide lock: threads can share it but do not run on it in parallel. CPU contexts and
 * CPU streams run in parallel with each other; each call uses the CPU thread pool (CASG_THREADS,
 * process-wide) when no other call holds it and runs on its own thread when one does, with the
 * same result. casg_last_error() is per thread. A handle must not be freed while another thread
 * is still in a call on it.
 *
 * ABI: in 0.x a minor release (0.2 -> 0.3) may change the ABI (the shared library's soname
 * carries MAJOR.MINOR); a patch release does not. Structs may gain fields at the end: initialise
 * casg_context_params and casg_options with their casg_default_*() function, so that a program
 * rebuilt against a newer header gets the new fields' defaults. */
#ifndef CASG_CASG_H
#define CASG_CASG_H

#include <stddef.h>
#include <stdint.h>

#define CASG_VERSION_MAJOR 0
#define CASG_VERSION_MINOR 2
#define CASG_VERSION_PATCH 0

/* Exported from the shared library, which hides every other symbol. */
#define CASG_API __attribute__((visibility("default")))

#ifdef __cplusplus
extern "C" {
#endif

typedef enum casg_status {
  CASG_OK = 0,
  CASG_ERROR_INVALID_ARGUMENT = 1, /* a NULL pointer, a value out of range, NaN in the PCM,
                                      malformed word timings */
  CASG_ERROR_NOT_FOUND = 2,        /* a file or directory that does not exist */
  CASG_ERROR_BAD_MODEL = 3, /* a model directory (or its WavLM) casg cannot load (the file named) */
  CASG_ERROR_BAD_AUDIO = 4, /* undecodable audio, or PCM empty / too short */
  CASG_ERROR_BAD_STYLE = 5, /* a style BVH unreadable or not on the model's skeleton */
  CASG_ERROR_BUFFER_TOO_SMALL = 6, /* nothing written; the size needed is returned */
  CASG_ERROR_DEVICE = 7,           /* no Vulkan device, a bad index, a device failure */
  CASG_ERROR_UNSUPPORTED = 8,      /* the model needs what this API does not do (see message) */
  CASG_ERROR_STATE = 9,            /* e.g. a push to a finished stream */
  CASG_ERROR_OUT_OF_MEMORY = 10,
  CASG_ERROR_IO = 11,     /* an output file that cannot be written */
  CASG_ERROR_FAILED = 12, /* any other failure; the message says what */
  /* Not a status: makes the enum int-wide (as Vulkan's _MAX_ENUM), so that any int a C program
   * passes is a value of the type for the C++ code that reads it. */
  CASG_STATUS_MAX_ENUM = 0x7fffffff
} casg_status;

/* "0.2.0": the library's version (the macros above are the header's). */
CASG_API const char* casg_version(void);
/* The calling thread's last error message ("" if none yet). Valid until the thread's next casg
 * call that fails. */
CASG_API const char* casg_last_error(void);
/* A constant name for a status ("CASG_ERROR_NOT_FOUND"; "unknown" for other values). */
CASG_API const char* casg_status_name(casg_status status);
/* Frees memory casg returned (PCM, BVH text). NULL is a no-op. */
CASG_API void casg_free_buffer(void* buffer);

/* ---- Contexts ---- */

typedef enum casg_backend {
  CASG_BACKEND_VULKAN = 0, /* GLSL compute kernels on a Vulkan device (Mesa's lavapipe on a CPU) */
  CASG_BACKEND_CPU = 1,    /* the Eigen reference, threaded on the CPU pool */
  CASG_BACKEND_MAX_ENUM = 0x7fffffff /* not a backend: int-wide, as CASG_STATUS_MAX_ENUM */
} casg_backend;

typedef struct casg_context_params {
  casg_backend backend;
  /* Vulkan device by index (the order of `casg devices`), or -1: the CASG_DEVICE variable or the
   * best device (discrete > integrated > virtual > CPU). A process runs on one device: once a
   * Vulkan context exists, a context asking for another index fails with CASG_ERROR_DEVICE. */
  int device_index;
} casg_context_params;

CASG_API casg_context_params casg_default_context_params(void); /* Vulkan, device -1 */

/* Vulkan devices present (0 where the loader finds none). */
CASG_API casg_status casg_device_count(int* count);

typedef struct casg_context casg_context;

/* Loads a model directory (config.json, model.safetensors, skeleton.bvh; docs/MODEL.md) onto
 * the backend. params NULL: casg_default_context_params(). On success *out is a new context to
 * release with casg_free(); on failure *out is NULL. A model with a WavLM branch loads the WavLM
 * its config names (wavlm.path), as `casg generate` does without --wavlm. */
CASG_API casg_status casg_init(const char* model_dir, const casg_context_params* params,
                               casg_context** out);
/* Releases a context. Streams begun on it keep what they need and stay usable. NULL: no-op. */
CASG_API void casg_free(casg_context* ctx);

typedef struct casg_model_info {
  int sample_rate;   /* Hz of the PCM the generate and stream functions take */
  double frame_rate; /* motion frames per second */
  int frame_dims; /* floats per frame: the prediction layout (docs/MOTION.md), 15 + 15 x joints */
  int joints;     /* skeleton joints */
  int trained;    /* 0: seeded random weights from `casg init` (the motion is noise) */
} casg_model_info;

CASG_API casg_status casg_get_model_info(const casg_context* ctx, casg_model_info* info);

/* Frames a generation from n_samples of PCM gives: round(duration x frame rate). */
CASG_API casg_status casg_frames_for_samples(const casg_context* ctx, size_t n_samples,
                                             size_t* n_frames);

/* Decodes an audio file (WAV, FLAC, OGG; libsndfile), mixed to mono, resampled to the model's
 * rate. *samples is new memory for casg_free_buffer(). */
CASG_API casg_status casg_decode_audio(const casg_context* ctx, const char* path, float** samples,
                                       size_t* n_samples);

/* ---- Generation ---- */

typedef struct casg_options {
  uint64_t seed;         /* the sampling noise's seed (the style's, an mdn head's) */
  float temperature;     /* 0-10. The style: 0: z = mu; else z = mu + temperature x sigma x
                            eps. A token head's codes and an mdn head's frames: 0 the most
                            likely, 1 the trained distribution */
  int sem;               /* 1: SEM refinement as the model's config says; 0: off */
  float sem_weight;      /* < 0: the config's sem.weight; else the SEM's blend weight, 0-1 */
  const char* style_bvh; /* a reference clip (BVH on the model's skeleton), or NULL: the model's
                            default style */
} casg_options;

CASG_API casg_options
casg_default_options(void); /* seed 0, temperature 0, sem 1, weight -1, no style */

/* Generates from mono PCM at the model's rate (options NULL: the defaults) into frames, a caller
 * buffer of max_frames x frame_dims floats, row-major. *n_frames is the frame count
 * (casg_frames_for_samples). frames NULL with max_frames 0 only sets *n_frames (the two-call
 * pattern); a smaller max_frames is CASG_ERROR_BUFFER_TOO_SMALL with *n_frames set and nothing
 * written or generated. Values are in raw units with the root integrated (docs/MOTION.md).
 * A model whose config normalises loudness (audio.loudness_normalize) has it done here, to the
 * whole clip, as the CLI does to every file it reads. */
CASG_API casg_status casg_generate(casg_context* ctx, const float* samples, size_t n_samples,
                                   const casg_options* options, float* frames, size_t max_frames,
                                   size_t* n_frames);

/* One item of a batch: its input, its own style (NULL: the options' style) and its output, as
 * for casg_generate. */
typedef struct casg_batch_item {
  const float* samples;
  size_t n_samples;
  const char* style_bvh;
  float* frames; /* caller buffer of max_frames x frame_dims floats */
  size_t max_frames;
  size_t n_frames; /* out: the item's frame count */
} casg_batch_item;

/* Generates every item in one batch (one submission on Vulkan); each item's frames equal those
 * of casg_generate on it alone. Every buffer is checked first: if any is too small, every
 * n_frames is set, nothing is generated and the call gives CASG_ERROR_BUFFER_TOO_SMALL. */
CASG_API casg_status casg_generate_batch(casg_context* ctx, casg_batch_item* items, size_t n_items,
                                         const casg_options* options);

/* Frames (n_frames x frame_dims, as generated) as BVH text on the model's skeleton at its frame
 * rate; *bvh is a NUL-terminated string for casg_free_buffer(). */
CASG_API casg_status casg_frames_to_bvh(const casg_context* ctx, const float* frames,
                                        size_t n_frames, char** bvh);
/* The same BVH written to path whole or not at all (a temp file beside it, then renamed). */
CASG_API casg_status casg_write_bvh(const casg_context* ctx, const float* frames, size_t n_frames,
                                    const char* path);
/* casg_generate, then casg_frames_to_bvh. */
CASG_API casg_status casg_generate_bvh(casg_context* ctx, const float* samples, size_t n_samples,
                                       const casg_options* options, char** bvh);

/* ---- Streaming ----
 * Push PCM chunks as they arrive; each frame becomes final as soon as all the audio it depends
 * on is there and is queued in the stream; pull takes queued frames out; finish ends the audio
 * and queues the rest. The frames equal casg_generate's on the whole audio (up to float
 * rounding of the mel front end's differently blocked GEMMs: relative error below 1e-5 in the
 * tests). Not for models with a WavLM branch or that normalise loudness over the whole clip
 * (CASG_ERROR_UNSUPPORTED), as in the CLI. */

typedef struct casg_stream casg_stream;

/* A new stream on the context's model and backend (options as for casg_generate, read now). */
CASG_API casg_status casg_stream_begin(casg_context* ctx, const casg_options* options,
                                       casg_stream** out);
/* Appends n_samples of PCM at the model's rate (n_samples 0 is allowed). */
CASG_API casg_status casg_stream_push(casg_stream* stream, const float* samples, size_t n_samples);
/* casg_stream_push on n_streams streams at once, samples[i] (n_samples[i] of them) to
 * streams[i]: on Vulkan their work is one submission, so one wait serves them all (each stream's
 * kernels still run as its own dispatches: this saves submissions, not arithmetic). The frames
 * queued equal those of a casg_stream_push on each. The streams must be distinct, unfinished and
 * on one backend (they may come from different contexts and models); a failure leaves every
 * stream of the call failed. */
CASG_API casg_status casg_stream_push_batch(casg_stream* const* streams,
                                            const float* const* samples, const size_t* n_samples,
                                            size_t n_streams);
/* Ends the audio: every remaining frame is queued. The whole stream must hold enough audio for a
 * generation (CASG_ERROR_BAD_AUDIO otherwise). Push and finish after finish: CASG_ERROR_STATE.
 * A stream whose finish, or whose push past its arguments' checks, failed stays failed: every
 * later call on it but casg_stream_free returns CASG_ERROR_STATE with the first failure's
 * message. */
CASG_API casg_status casg_stream_finish(casg_stream* stream);
/* Frames queued and not yet pulled. */
CASG_API casg_status casg_stream_pending(const casg_stream* stream, size_t* n_frames);
/* Moves up to max_frames queued frames, oldest first, into frames (max_frames x frame_dims
 * floats); *n_frames is how many (0 if none are queued). */
CASG_API casg_status casg_stream_pull(casg_stream* stream, float* frames, size_t max_frames,
                                      size_t* n_frames);
/* Releases a stream (finished or not). NULL: no-op. */
CASG_API void casg_stream_free(casg_stream* stream);

/* ---- Word timings ----
 * The words of a take, as a TTS engine or an aligner times them, carried to a TextGrid beside its
 * motion (the take `casg data prepare --clip` and `casg eval sem` read). Generation conditions on
 * the audio alone: words do not change the motion. */

typedef struct casg_word {
  const char* text; /* UTF-8, NUL-terminated */
  double start;     /* seconds; -1 for a plain-text transcript's untimed words */
  double end;
} casg_word;

/* Reads the words of a transcript file, any format `casg generate --words` reads (docs/CLI.md
 * "Word timings": TextGrid, casg's and whisper's JSON, Amazon Polly, Azure / edge-tts, ElevenLabs
 * and Google Cloud TTS word events, JSON Lines; a .txt gives untimed words). *words is one block
 * for casg_free_buffer() (the texts live in it), *n_words its length. A missing file is
 * CASG_ERROR_NOT_FOUND, a malformed one CASG_ERROR_INVALID_ARGUMENT naming the field. */
CASG_API casg_status casg_load_words(const char* path, casg_word** words, size_t* n_words);
/* The same from JSON text in memory (n_bytes of it, any of the JSON shapes or JSON Lines). */
CASG_API casg_status casg_parse_words(const char* json, size_t n_bytes, casg_word** words,
                                      size_t* n_words);
/* Writes words as a Praat TextGrid (one "words" tier over [0, duration] s, pauses as empty
 * intervals; casg's transcript reader gives the same words back exactly), whole or not at all.
 * The words must be timed, in order, not overlapping and within the duration. */
CASG_API casg_status casg_write_textgrid(const char* path, const casg_word* words, size_t n_words,
                                         double duration);

#ifdef __cplusplus
}
#endif

#endif /* CASG_CASG_H */
