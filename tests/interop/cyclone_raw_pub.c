/* A Cyclone DDS C writer of raw sensor samples (ecompass/raw/mag, /raw/accel, /raw/gyro) for a
 * module held still, level, pointing at HEADING_DEG: the Fast DDS calibrator and fusion process
 * it like the reader's own output.
 *   cyclone_raw_pub SENSOR_ID HEADING_DEG RATE_HZ DURATION_S
 * Field model: 50 uT, dip 60 deg, no hard/soft iron. Domain from ECOMPASS_DOMAIN. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "ecompass.h"

static dds_entity_t make_writer(dds_entity_t pp, const dds_topic_descriptor_t* desc,
                                const char* name) {
  dds_entity_t tp = dds_create_topic(pp, desc, name, NULL, NULL);
  if (tp < 0) return tp;
  /* Offered QoS must satisfy deploy/profiles ecompass.sample.reader (deadline 0.5 s, lease 2 s). */
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_deadline(q, DDS_MSECS(500));
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_SECS(2));
  dds_entity_t wr = dds_create_writer(pp, tp, q, NULL);
  dds_delete_qos(q);
  return wr;
}

static void stamp(ecompass_Stamp* s, dds_time_t t) {
  s->sec = (int32_t)(t / DDS_NSECS_IN_SEC);
  s->nanosec = (uint32_t)(t % DDS_NSECS_IN_SEC);
}

int main(int argc, char** argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: %s SENSOR_ID HEADING_DEG RATE_HZ DURATION_S\n", argv[0]);
    return 2;
  }
  const char* sensor = argv[1];
  const double psi = atof(argv[2]) * M_PI / 180.0;
  const double rate = atof(argv[3]);
  const double duration = atof(argv[4]);
  const char* dom = getenv("ECOMPASS_DOMAIN");
  dds_entity_t pp = dds_create_participant(dom ? (dds_domainid_t)atoi(dom) : 0, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "cyclone: create_participant: %s\n", dds_strretcode(-pp));
    return 1;
  }
  dds_entity_t wm = make_writer(pp, &ecompass_MagSample_desc, "ecompass/raw/mag");
  dds_entity_t wa = make_writer(pp, &ecompass_AccelSample_desc, "ecompass/raw/accel");
  dds_entity_t wg = make_writer(pp, &ecompass_GyroSample_desc, "ecompass/raw/gyro");
  if (wm < 0 || wa < 0 || wg < 0) {
    fprintf(stderr, "cyclone: create_writer failed\n");
    return 1;
  }
  /* Level body, yaw psi: field in body = R_z(-psi) * field_ned. */
  const double f = 50.0, dip = 60.0 * M_PI / 180.0;
  const double n = f * cos(dip), d = f * sin(dip);
  const double bx = n * cos(psi), by = -n * sin(psi), bz = d;
  const dds_duration_t period = (dds_duration_t)(1e9 / rate);
  const long total = (long)(duration * rate);
  printf("cyclone publishing %ld samples per sensor\n", total);
  fflush(stdout);
  dds_time_t next = dds_time();
  for (long i = 0; i < total; ++i) {
    dds_time_t now = dds_time();
    ecompass_MagSample m;
    memset(&m, 0, sizeof m);
    strncpy(m.sensor_id, sensor, sizeof m.sensor_id - 1);
    stamp(&m.stamp, now);
    m.seq = (uint64_t)i;
    m.field_uT.x = bx;
    m.field_uT.y = by;
    m.field_uT.z = bz;
    ecompass_AccelSample a;
    memset(&a, 0, sizeof a);
    strncpy(a.sensor_id, sensor, sizeof a.sensor_id - 1);
    stamp(&a.stamp, now);
    a.seq = (uint64_t)i;
    a.specific_force_mps2.z = -9.80665;
    ecompass_GyroSample g;
    memset(&g, 0, sizeof g);
    strncpy(g.sensor_id, sensor, sizeof g.sensor_id - 1);
    stamp(&g.stamp, now);
    g.seq = (uint64_t)i;
    if (dds_write(wa, &a) < 0 || dds_write(wg, &g) < 0 || dds_write(wm, &m) < 0) {
      fprintf(stderr, "cyclone: write failed at %ld\n", i);
      return 1;
    }
    next += period;
    const dds_time_t wait = next - dds_time();
    if (wait > 0) dds_sleepfor(wait);
  }
  dds_sleepfor(DDS_MSECS(500));
  dds_delete(pp);
  return 0;
}
