/* A C99 program built against the installed comocap package's render component: one small
 * off-screen frame (the floor grid and two overlay markers) drawn with the shaders the renderer
 * finds by itself, and the directory it read them from printed and checked.
 *
 *   consumer_render EXPECTED_SHADER_DIR   draws; exit 0 when the frame has the floor and markers and
 *                                         the shaders came from EXPECTED_SHADER_DIR
 *   consumer_render --missing TEXT        creation must fail with FILE_IO, its message naming TEXT
 * Exit 77: no OSMesa on this machine (the caller skips the frame). */
#include <comocap/comocap_render.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SIZE 64

int main(int argc, char** argv) {
  comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
  comocap_render_frame_info frame = COMOCAP_RENDER_FRAME_INFO_INIT;
  comocap_render_marker markers[2];
  comocap_renderer renderer = NULL;
  const char* dir = NULL;
  static uint8_t pixels[SIZE * SIZE * 4];
  uint32_t size = 0, i, distinct = 0;
  comocap_result r;

  if (argc != 2 && !(argc == 3 && strcmp(argv[1], "--missing") == 0)) {
    fprintf(stderr, "usage: consumer_render EXPECTED_SHADER_DIR | --missing TEXT\n");
    return 2;
  }
  ci.width = SIZE;
  ci.height = SIZE;
  r = comocap_renderer_create(&ci, &renderer);
  if (r == COMOCAP_ERROR_GL_CONTEXT) {
    printf("consumer_render: no off-screen GL context here (%s); skipped\n", comocap_thread_last_error());
    return 77;
  }
  if (argc == 3) {
    printf("consumer_render: create gave %s: %s\n", comocap_result_to_string(r), comocap_thread_last_error());
    if (r != COMOCAP_ERROR_FILE_IO || strstr(comocap_thread_last_error(), argv[2]) == NULL) {
      fprintf(stderr, "expected FILE_IO naming %s\n", argv[2]);
      comocap_renderer_destroy(renderer);
      return 1;
    }
    return 0;
  }
  if (COMOCAP_FAILED(r)) {
    fprintf(stderr, "comocap_renderer_create: %s: %s\n", comocap_result_to_string(r), comocap_thread_last_error());
    return 1;
  }
  if (COMOCAP_FAILED(comocap_renderer_get_shader_dir(renderer, &dir))) return 1;
  printf("consumer_render: shaders from %s\n", dir);
  if (strcmp(dir, argv[1]) != 0) {
    fprintf(stderr, "expected the shaders of %s\n", argv[1]);
    return 1;
  }
  memset(markers, 0, sizeof markers);
  markers[0].position[1] = 0.9f;
  markers[1].position[0] = 0.3f;
  markers[1].position[1] = 1.2f;
  markers[1].environment = 1;
  frame.markers = markers;
  frame.marker_count = 2;
  r = comocap_renderer_draw(renderer, &frame);
  if (COMOCAP_SUCCEEDED(r)) r = comocap_renderer_read_pixels(renderer, sizeof pixels, &size, pixels);
  if (COMOCAP_FAILED(r)) {
    fprintf(stderr, "draw/read: %s: %s\n", comocap_result_to_string(r), comocap_renderer_last_error(renderer));
    return 1;
  }
  /* Something was drawn: pixels that differ from the first (the background). */
  for (i = 1; i < SIZE * SIZE; ++i)
    if (memcmp(pixels, pixels + 4 * i, 4) != 0) ++distinct;
  printf("consumer_render: %ux%u frame, %u pixels differ from the background\n", SIZE, SIZE, distinct);
  comocap_renderer_destroy(renderer);
  return distinct > 20 ? 0 : 1;
}
