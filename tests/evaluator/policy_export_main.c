/* Test main of the exported C header (policy_export_test.py): compiled with
 * the header as attractor_policy.h on the include path,
 *   policy_export_main OBS ACTIONS
 * reads raw float64 observations (N x ATTRACTOR_POLICY_OBS_DIM) from OBS and
 * writes attractor_policy's actions as raw float64 (N x
 * ATTRACTOR_POLICY_ACTION_DIM) to ACTIONS. Exit status 1 on an I/O error. */
#include <stdio.h>

#include "attractor_policy.h"

int main(int argc, char** argv) {
  FILE *in, *out;
  double row[ATTRACTOR_POLICY_OBS_DIM];
  float obs[ATTRACTOR_POLICY_OBS_DIM], action[ATTRACTOR_POLICY_ACTION_DIM];
  double result[ATTRACTOR_POLICY_ACTION_DIM];
  int j;
  if (argc != 3) return 1;
  in = fopen(argv[1], "rb");
  out = fopen(argv[2], "wb");
  if (!in || !out) return 1;
  while (fread(row, sizeof row, 1, in) == 1) {
    for (j = 0; j < ATTRACTOR_POLICY_OBS_DIM; ++j) obs[j] = (float)row[j];
    attractor_policy(obs, action);
    for (j = 0; j < ATTRACTOR_POLICY_ACTION_DIM; ++j) result[j] = action[j];
    if (fwrite(result, sizeof result, 1, out) != 1) return 1;
  }
  return fclose(in) != 0 || fclose(out) != 0;
}
