/* fake_g1: plays the Unitree G1's low-level DDS interface on CycloneDDS
 * (libddsc 0.10.2, the version unitree_sdk2 ships) for the bridge's tests.
 *
 * Publishes rt/lowstate (unitree_hg LowState_) at --rate Hz with a valid CRC
 * and mode_machine 5; reads rt/lowcmd (LowCmd_) and checks every frame: CRC
 * (computed here over the C struct image packed byte by byte, zero padding),
 * mode_machine echoed, mode_pr 0, motors 0-28 enabled, 29-34 off, values
 * finite. The 29 joints follow the commands as unit second-order plants
 * (I = 0.5 kg m^2, viscous 1 N m s/rad) so a controller can soft-start them.
 * Faults on request: frames with a bad CRC, NaN frames, a silent interval,
 * remote buttons pressed at given times. Writes a JSON report at the end.
 *
 * Usage: fake_g1 [--domain D] [--duration S] [--rate HZ] [--bad-crc-every N]
 *                [--nan FROM:TO] [--silent FROM:TO] [--press BIT@S ...]
 *                [--damping-kd KD] [--limits FILE] [--report FILE]
 *
 * --limits: 29 "lower upper" pairs (rad), one per motor slot: the joints stop
 * there (hard stops), as the robot's do.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "unitree_hg.h"

#define SLOTS 35
#define G1 29
#define MAX_PRESS 16
#define MAX_EVENTS 256

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* unitree_sdk2's Crc32Core over little-endian words, all but the last. */
static uint32_t crc32_core(const uint8_t *img, size_t len) {
  uint32_t crc = 0xFFFFFFFFu;
  size_t words = len / 4 - 1;
  for (size_t i = 0; i < words; i++) {
    uint32_t data = (uint32_t)img[4 * i] | (uint32_t)img[4 * i + 1] << 8 |
                    (uint32_t)img[4 * i + 2] << 16 | (uint32_t)img[4 * i + 3] << 24;
    uint32_t xbit = 1u << 31;
    for (int b = 0; b < 32; b++) {
      if (crc & 0x80000000u) {
        crc <<= 1;
        crc ^= 0x04C11DB7u;
      } else {
        crc <<= 1;
      }
      if (data & xbit) crc ^= 0x04C11DB7u;
      xbit >>= 1;
    }
  }
  return crc;
}

static void put_u32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static void put_f32(uint8_t *p, float v) { memcpy(p, &v, 4); }
static void put_i16(uint8_t *p, int16_t v) { memcpy(p, &v, 2); }

/* The C image of LowCmd_ (1004 bytes): [mode_pr, mode_machine, 0, 0], 35 x 28. */
static uint32_t lowcmd_crc(const unitree_hg_msg_dds__LowCmd_ *c) {
  uint8_t img[1004];
  memset(img, 0, sizeof img);
  img[0] = c->mode_pr;
  img[1] = c->mode_machine;
  for (int i = 0; i < SLOTS; i++) {
    uint8_t *m = img + 4 + 28 * i;
    const unitree_hg_msg_dds__MotorCmd_ *x = &c->motor_cmd[i];
    m[0] = x->mode;
    put_f32(m + 4, x->q);
    put_f32(m + 8, x->dq);
    put_f32(m + 12, x->tau);
    put_f32(m + 16, x->kp);
    put_f32(m + 20, x->kd);
    put_u32(m + 24, x->reserve);
  }
  for (int i = 0; i < 4; i++) put_u32(img + 984 + 4 * i, c->reserve[i]);
  put_u32(img + 1000, c->crc);
  return crc32_core(img, sizeof img);
}

/* The C image of LowState_ (2092 bytes). */
static uint32_t lowstate_crc(const unitree_hg_msg_dds__LowState_ *s) {
  uint8_t img[2092];
  memset(img, 0, sizeof img);
  put_u32(img, s->version[0]);
  put_u32(img + 4, s->version[1]);
  img[8] = s->mode_pr;
  img[9] = s->mode_machine;
  put_u32(img + 12, s->tick);
  const unitree_hg_msg_dds__IMUState_ *u = &s->imu_state;
  for (int i = 0; i < 4; i++) put_f32(img + 16 + 4 * i, u->quaternion[i]);
  for (int i = 0; i < 3; i++) put_f32(img + 32 + 4 * i, u->gyroscope[i]);
  for (int i = 0; i < 3; i++) put_f32(img + 44 + 4 * i, u->accelerometer[i]);
  for (int i = 0; i < 3; i++) put_f32(img + 56 + 4 * i, u->rpy[i]);
  put_i16(img + 68, u->temperature);
  for (int i = 0; i < SLOTS; i++) {
    uint8_t *m = img + 72 + 56 * i;
    const unitree_hg_msg_dds__MotorState_ *x = &s->motor_state[i];
    m[0] = x->mode;
    put_f32(m + 4, x->q);
    put_f32(m + 8, x->dq);
    put_f32(m + 12, x->ddq);
    put_f32(m + 16, x->tau_est);
    put_i16(m + 20, x->temperature[0]);
    put_i16(m + 22, x->temperature[1]);
    put_f32(m + 24, x->vol);
    put_u32(m + 28, x->sensor[0]);
    put_u32(m + 32, x->sensor[1]);
    put_u32(m + 36, x->motorstate);
    for (int k = 0; k < 4; k++) put_u32(m + 40 + 4 * k, x->reserve[k]);
  }
  memcpy(img + 2032, s->wireless_remote, 40);
  for (int i = 0; i < 4; i++) put_u32(img + 2072 + 4 * i, s->reserve[i]);
  put_u32(img + 2088, s->crc);
  return crc32_core(img, sizeof img);
}

struct press {
  int bit;
  double at;
};

struct event {
  double t;
  const char *kind;
};

int main(int argc, char **argv) {
  int domain = 0, rate = 500, bad_every = 0;
  double duration = 5.0, nan_from = -1, nan_to = -1, silent_from = -1, silent_to = -1, damping_kd = 8.0;
  const char *report = NULL;
  struct press presses[MAX_PRESS];
  double lower[G1], upper[G1];
  for (int i = 0; i < G1; i++) {
    lower[i] = -1e9;
    upper[i] = 1e9;
  }
  int npress = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const char *k = argv[i], *v = argv[i + 1];
    if (!strcmp(k, "--domain")) domain = atoi(v);
    else if (!strcmp(k, "--duration")) duration = atof(v);
    else if (!strcmp(k, "--rate")) rate = atoi(v);
    else if (!strcmp(k, "--bad-crc-every")) bad_every = atoi(v);
    else if (!strcmp(k, "--nan")) sscanf(v, "%lf:%lf", &nan_from, &nan_to);
    else if (!strcmp(k, "--damping-kd")) damping_kd = atof(v);
    else if (!strcmp(k, "--silent")) sscanf(v, "%lf:%lf", &silent_from, &silent_to);
    else if (!strcmp(k, "--press") && npress < MAX_PRESS) {
      sscanf(v, "%d@%lf", &presses[npress].bit, &presses[npress].at);
      npress++;
    } else if (!strcmp(k, "--limits")) {
      FILE *f = fopen(v, "r");
      if (!f) {
        fprintf(stderr, "fake_g1: cannot read %s\n", v);
        return 2;
      }
      for (int j = 0; j < G1; j++) {
        if (fscanf(f, "%lf %lf", &lower[j], &upper[j]) != 2) {
          fprintf(stderr, "fake_g1: %s: expected 29 pairs 'lower upper', line %d\n", v, j + 1);
          return 2;
        }
      }
      fclose(f);
    } else if (!strcmp(k, "--report")) report = v;
    else {
      fprintf(stderr, "fake_g1: unknown option %s\n", k);
      return 2;
    }
  }

  dds_entity_t dp = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (dp < 0) {
    fprintf(stderr, "fake_g1: dds_create_participant: %s\n", dds_strretcode(-dp));
    return 1;
  }
  dds_entity_t ts = dds_create_topic(dp, &unitree_hg_msg_dds__LowState__desc, "rt/lowstate", NULL, NULL);
  dds_entity_t tc = dds_create_topic(dp, &unitree_hg_msg_dds__LowCmd__desc, "rt/lowcmd", NULL, NULL);
  /* Default QoS, as unitree_sdk2: reliable writer, best-effort reader, keep last 1. */
  dds_entity_t wr = dds_create_writer(dp, ts, NULL, NULL);
  dds_qos_t *rq = dds_create_qos();
  dds_qset_history(rq, DDS_HISTORY_KEEP_LAST, 64);
  dds_entity_t rd = dds_create_reader(dp, tc, rq, NULL);
  dds_delete_qos(rq);
  if (ts < 0 || tc < 0 || wr < 0 || rd < 0) {
    fprintf(stderr, "fake_g1: creating endpoints failed\n");
    return 1;
  }

  static unitree_hg_msg_dds__LowState_ st;
  static unitree_hg_msg_dds__LowCmd_ last;
  int have_cmd = 0;
  float q[G1] = {0}, dq[G1] = {0};
  long sent = 0, received = 0, crc_fail = 0, mm_bad = 0, pr_bad = 0, mode_bad = 0, nonfinite = 0;
  long damping_frames = 0, command_frames = 0, bad_sent = 0, nan_sent = 0;
  double max_abs_tau = 0, max_abs_kp = 0, first_cmd_t = -1, last_cmd_t = -1;
  struct event events[MAX_EVENTS];
  int nevents = 0;
  const char *kind_was = "none";
  const double dt = 1.0 / rate;
  const double t0 = now_s();
  double next = t0;
  while (1) {
    double t = now_s() - t0;
    if (t >= duration) break;
    /* Commands. */
    void *samples[1];
    dds_sample_info_t info[1];
    static unitree_hg_msg_dds__LowCmd_ buf;
    samples[0] = &buf;
    while (dds_take(rd, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data) continue;
      received++;
      if (lowcmd_crc(&buf) != buf.crc) crc_fail++;
      if (buf.mode_machine != 5) mm_bad++;
      if (buf.mode_pr != 0) pr_bad++;
      int damping = 1, finite = 1;
      for (int i = 0; i < SLOTS; i++) {
        const unitree_hg_msg_dds__MotorCmd_ *m = &buf.motor_cmd[i];
        if ((i < G1) != (m->mode == 1)) mode_bad++;
        float v[5] = {m->q, m->dq, m->tau, m->kp, m->kd};
        for (int k = 0; k < 5; k++) if (!isfinite(v[k])) finite = 0;
        if (i < G1) {
          if (m->kp != 0.0f || m->tau != 0.0f || fabsf(m->kd - (float)damping_kd) > 1e-6f) damping = 0;
          if (fabs(m->tau) > max_abs_tau) max_abs_tau = fabs(m->tau);
          if (fabs(m->kp) > max_abs_kp) max_abs_kp = fabs(m->kp);
        }
      }
      if (!finite) nonfinite++;
      const char *kind = damping ? "damping" : "commands";
      if (damping) damping_frames++; else command_frames++;
      if (strcmp(kind, kind_was) && nevents < MAX_EVENTS) {
        events[nevents].t = t;
        events[nevents].kind = kind;
        nevents++;
        kind_was = kind;
      }
      if (!damping) {
        if (first_cmd_t < 0) first_cmd_t = t;
        last_cmd_t = t;
      }
      last = buf;
      have_cmd = 1;
    }
    if (now_s() - t0 < next - t0) {
      struct timespec ts2 = {0, 100000};
      nanosleep(&ts2, NULL);
      continue;
    }
    next += dt;
    /* The plant: unit second-order joints under the newest command. */
    for (int i = 0; i < G1; i++) {
      double tau = 0;
      if (have_cmd && last.motor_cmd[i].mode == 1) {
        const unitree_hg_msg_dds__MotorCmd_ *m = &last.motor_cmd[i];
        tau = m->kp * (m->q - q[i]) + m->kd * (m->dq - dq[i]) + m->tau;
      }
      if (!isfinite(tau)) tau = 0;
      dq[i] += (float)(dt * (tau - 1.0 * dq[i]) / 0.5);
      q[i] += (float)(dt * dq[i]);
      if (q[i] < lower[i]) {
        q[i] = (float)lower[i];
        if (dq[i] < 0) dq[i] = 0;
      }
      if (q[i] > upper[i]) {
        q[i] = (float)upper[i];
        if (dq[i] > 0) dq[i] = 0;
      }
    }
    if (t >= silent_from && t < silent_to) continue;
    memset(&st, 0, sizeof st);
    st.mode_machine = 5;
    st.tick = (uint32_t)(t * 1000.0);
    st.imu_state.quaternion[0] = 1.0f;
    st.imu_state.accelerometer[2] = 9.81f;
    for (int i = 0; i < G1; i++) {
      st.motor_state[i].mode = 1;
      st.motor_state[i].q = q[i];
      st.motor_state[i].dq = dq[i];
    }
    for (int p = 0; p < npress; p++) {
      if (t >= presses[p].at && t < presses[p].at + 0.2) {
        uint16_t keys;
        memcpy(&keys, st.wireless_remote + 2, 2);
        keys |= (uint16_t)(1u << presses[p].bit);
        memcpy(st.wireless_remote + 2, &keys, 2);
      }
    }
    if (t >= nan_from && t < nan_to) {
      st.motor_state[3].q = NAN;
      nan_sent++;
    }
    st.crc = lowstate_crc(&st);
    if (bad_every > 0 && sent % bad_every == bad_every - 1) {
      st.crc ^= 1u;
      bad_sent++;
    }
    if (dds_write(wr, &st) == DDS_RETCODE_OK) sent++;
  }
  dds_publication_matched_status_t pm;
  dds_subscription_matched_status_t sm;
  dds_get_publication_matched_status(wr, &pm);
  dds_get_subscription_matched_status(rd, &sm);
  FILE *out = report ? fopen(report, "w") : stdout;
  if (!out) out = stdout;
  fprintf(out,
          "{\"lowstate_sent\":%ld,\"bad_crc_sent\":%ld,\"nan_sent\":%ld,\"lowcmd_received\":%ld,"
          "\"crc_failures\":%ld,\"mode_machine_mismatches\":%ld,\"mode_pr_mismatches\":%ld,"
          "\"motor_mode_errors\":%ld,\"non_finite\":%ld,\"damping_frames\":%ld,\"command_frames\":%ld,"
          "\"max_abs_tau\":%g,\"max_abs_kp\":%g,\"first_command_s\":%g,\"last_command_s\":%g,"
          "\"matched_readers\":%u,\"matched_writers\":%u,\"t0_monotonic_s\":%.6f,\"events\":[",
          sent, bad_sent, nan_sent, received, crc_fail, mm_bad, pr_bad, mode_bad, nonfinite,
          damping_frames, command_frames, max_abs_tau, max_abs_kp, first_cmd_t, last_cmd_t,
          pm.current_count, sm.current_count, t0);
  for (int e = 0; e < nevents; e++)
    fprintf(out, "%s{\"t\":%.4f,\"kind\":\"%s\"}", e ? "," : "", events[e].t, events[e].kind);
  fprintf(out, "]}\n");
  if (out != stdout) fclose(out);
  dds_delete(dp);
  return 0;
}
