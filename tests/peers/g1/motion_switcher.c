/*
 * A test peer on CycloneDDS 0.10.2 that plays the G1's MotionSwitcher service
 * (../shared/notes/g1-lowlevel-dds.md, section 4.1): it reads Request_ on
 * rt/api/motion_switcher/request and answers each with a Response_ on
 * rt/api/motion_switcher/response carrying the request's identity:
 *   CheckMode (1001)   -> status 0, data {"name":"<mode>","form":"0"}
 *   ReleaseMode (1003) -> status 0, the mode becomes "" (debug mode)
 *   SelectMode (1002)  -> status 0, the mode becomes the parameter's name
 *   anything else      -> status 7001 (not supported here)
 * Writes a JSON report at the end (calls by kind, the final mode).
 *
 * Usage: motion_switcher [--domain D] [--duration S] [--mode NAME]
 *                        [--report FILE]
 */
#include "unitree_api.h"
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  int domain = 0;
  double duration = 10.0;
  char mode[64] = "ai";
  const char *report = NULL;
  for (int i = 1; i + 1 < argc; i += 2) {
    const char *k = argv[i], *v = argv[i + 1];
    if (!strcmp(k, "--domain")) domain = atoi(v);
    else if (!strcmp(k, "--duration")) duration = atof(v);
    else if (!strcmp(k, "--mode")) snprintf(mode, sizeof mode, "%s", v);
    else if (!strcmp(k, "--report")) report = v;
    else {
      fprintf(stderr, "motion_switcher: unknown option %s\n", k);
      return 2;
    }
  }
  dds_entity_t dp = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (dp < 0) {
    fprintf(stderr, "motion_switcher: dds_create_participant: %s\n", dds_strretcode(-dp));
    return 1;
  }
  dds_entity_t tq = dds_create_topic(dp, &unitree_api_msg_dds__Request__desc,
                                     "rt/api/motion_switcher/request", NULL, NULL);
  dds_entity_t tr = dds_create_topic(dp, &unitree_api_msg_dds__Response__desc,
                                     "rt/api/motion_switcher/response", NULL, NULL);
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 16);
  dds_entity_t rd = dds_create_reader(dp, tq, q, NULL);
  dds_entity_t wr = dds_create_writer(dp, tr, q, NULL);
  dds_delete_qos(q);
  if (tq < 0 || tr < 0 || rd < 0 || wr < 0) {
    fprintf(stderr, "motion_switcher: creating endpoints failed\n");
    return 1;
  }
  long check = 0, release = 0, select_ = 0, other = 0;
  const double t0 = now_s();
  while (now_s() - t0 < duration) {
    void *samples[1] = {NULL};
    dds_sample_info_t info[1];
    while (dds_take(rd, samples, info, 1, 1) > 0) {
      unitree_api_msg_dds__Request_ *req = samples[0];
      if (info[0].valid_data) {
        char data[160] = "";
        int code = 0;
        switch (req->header.identity.api_id) {
        case 1001:
          check++;
          snprintf(data, sizeof data, "{\"name\":\"%s\",\"form\":\"0\"}", mode);
          break;
        case 1003:
          release++;
          mode[0] = '\0';
          break;
        case 1002: {
          select_++;
          const char *n = req->parameter ? strstr(req->parameter, "\"name\"") : NULL;
          const char *a = n ? strchr(n + 6, '"') : NULL;
          const char *b = a ? strchr(a + 1, '"') : NULL;
          if (a && b && (size_t)(b - a - 1) < sizeof mode) {
            memcpy(mode, a + 1, (size_t)(b - a - 1));
            mode[b - a - 1] = '\0';
          } else {
            code = 7002;
          }
          break;
        }
        default:
          other++;
          code = 7001;
        }
        unitree_api_msg_dds__Response_ res;
        memset(&res, 0, sizeof res);
        res.header.identity = req->header.identity;
        res.header.status.code = code;
        res.data = data;
        dds_write(wr, &res);
      }
      dds_return_loan(rd, samples, 1);
      samples[0] = NULL;
    }
    dds_sleepfor(DDS_MSECS(1));
  }
  FILE *out = report ? fopen(report, "w") : stdout;
  if (!out) out = stdout;
  fprintf(out,
          "{\"check_mode\":%ld,\"release_mode\":%ld,\"select_mode\":%ld,\"other\":%ld,"
          "\"final_mode\":\"%s\"}\n",
          check, release, select_, other, mode);
  if (out != stdout) fclose(out);
  dds_delete(dp);
  return 0;
}
