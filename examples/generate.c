/* Speech in, gestures out through libcasg: generate MODEL_DIR SPEECH.wav OUT.bvh */
#include <casg/casg.h>
#include <stdio.h>
#include <stdlib.h>

static int fail(const char* what, casg_status s) {
  fprintf(stderr, "generate: %s: %s (%s)\n", what, casg_last_error(), casg_status_name(s));
  return 1;
}

int main(int argc, char** argv) {
  if (argc != 4) return fprintf(stderr, "usage: generate MODEL_DIR SPEECH.wav OUT.bvh\n"), 2;
  casg_context* ctx = NULL;
  casg_status s = casg_init(argv[1], NULL, &ctx); /* the default Vulkan device */
  if (s != CASG_OK) return fail("model", s);
  casg_model_info info;
  float *pcm = NULL, *frames = NULL;
  size_t n_samples = 0, n_frames = 0;
  int rc = 1;
  if ((s = casg_get_model_info(ctx, &info)) != CASG_OK) {
    fail("info", s);
    goto done;
  }
  if ((s = casg_decode_audio(ctx, argv[2], &pcm, &n_samples)) != CASG_OK) {
    fail("audio", s);
    goto done;
  }
  casg_frames_for_samples(ctx, n_samples, &n_frames);
  frames = malloc(n_frames * (size_t)info.frame_dims * sizeof(float));
  if (!frames) {
    fprintf(stderr, "generate: out of memory\n");
    goto done;
  }
  if ((s = casg_generate(ctx, pcm, n_samples, NULL, frames, n_frames, &n_frames)) != CASG_OK) {
    fail("generate", s);
    goto done;
  }
  if ((s = casg_write_bvh(ctx, frames, n_frames, argv[3])) != CASG_OK) {
    fail("write", s);
    goto done;
  }
  printf("%s: %zu frames at %g fps\n", argv[3], n_frames, info.frame_rate);
  rc = 0;
done:
  free(frames);
  casg_free_buffer(pcm);
  casg_free(ctx);
  return rc;
}
