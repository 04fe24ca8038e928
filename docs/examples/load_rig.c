/* load_rig.c - loads a rig file (docs/rig-format.md) and checks a tracker can be made from it.
 *
 * Usage: load_rig [FILE]   (default: docs/examples/two-people.rig.json, from the repository root)
 * Prints the rig's counts, or the error and its message; exit code 0 only when a tracker could be
 * created from the file. */
#include <comocap/comocap.h>
#include <stdio.h>

int main(int argc, char** argv) {
  const char* path = argc > 1 ? argv[1] : "docs/examples/two-people.rig.json";
  comocap_rig rig = NULL;
  comocap_tracker tracker = NULL;
  uint32_t users = 0, body = 0, environment = 0;
  comocap_result r;

  if (COMOCAP_FAILED(comocap_rig_create(&rig))) return 1;
  r = comocap_rig_load_json(rig, path);
  if (COMOCAP_SUCCEEDED(r)) r = comocap_tracker_create(rig, NULL, &tracker);
  if (COMOCAP_FAILED(r)) {
    /* Both calls report on the rig: the message names the file, the entry and the problem. */
    fprintf(stderr, "%s: %s\n", comocap_result_to_string(r), comocap_rig_last_error(rig));
    comocap_rig_destroy(rig);
    return 1;
  }
  comocap_rig_get_counts(rig, &users, &body, &environment);
  printf("%s: %u users, %u body and %u environment transceivers\n", path, (unsigned)users,
         (unsigned)body, (unsigned)environment);
  comocap_tracker_destroy(tracker);
  comocap_rig_destroy(rig);
  return 0;
}
