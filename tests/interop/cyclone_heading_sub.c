/* A Cyclone DDS C subscriber of ecompass/heading, built from idl/ecompass.idl with Cyclone's own
 * idlc: the proof that any DDS application can read the compass with the IDL alone.
 *   cyclone_heading_sub SENSOR_ID COUNT TIMEOUT_S
 * Prints "heading seq=<n> deg=<h> sensor=<id> producer=<p>" per sample; exits 0 after COUNT
 * samples of SENSOR_ID, 1 on timeout. Domain from ECOMPASS_DOMAIN (default 0). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "ecompass.h"

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s SENSOR_ID COUNT TIMEOUT_S\n", argv[0]);
    return 2;
  }
  const char* sensor = argv[1];
  const int count = atoi(argv[2]);
  const dds_time_t deadline = dds_time() + DDS_SECS(atoi(argv[3]));
  const char* dom = getenv("ECOMPASS_DOMAIN");
  dds_entity_t pp = dds_create_participant(dom ? (dds_domainid_t)atoi(dom) : 0, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "cyclone: create_participant: %s\n", dds_strretcode(-pp));
    return 1;
  }
  dds_entity_t tp = dds_create_topic(pp, &ecompass_Heading_desc, "ecompass/heading", NULL, NULL);
  if (tp < 0) {
    fprintf(stderr, "cyclone: create_topic: %s\n", dds_strretcode(-tp));
    return 1;
  }
  /* Same intent as deploy/profiles ecompass.heading.reader. */
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
  dds_qset_ownership(q, DDS_OWNERSHIP_EXCLUSIVE);
  dds_entity_t rd = dds_create_reader(pp, tp, q, NULL);
  dds_delete_qos(q);
  if (rd < 0) {
    fprintf(stderr, "cyclone: create_reader: %s\n", dds_strretcode(-rd));
    return 1;
  }
  printf("cyclone subscribed\n");
  fflush(stdout);
  int got = 0;
  while (got < count && dds_time() < deadline) {
    void* samples[1] = {NULL};
    dds_sample_info_t infos[1];
    dds_return_t n = dds_take(rd, samples, infos, 1, 1);
    if (n <= 0) {
      dds_sleepfor(DDS_MSECS(5));
      continue;
    }
    const ecompass_Heading* h = (const ecompass_Heading*)samples[0];
    if (infos[0].valid_data && strcmp(h->sensor_id, sensor) == 0) {
      printf("heading seq=%llu deg=%.4f pitch=%.4f roll=%.4f sensor=%s producer=%s flags=%u\n",
             (unsigned long long)h->seq, h->magnetic_heading_deg, h->pitch_deg, h->roll_deg,
             h->sensor_id, h->producer, (unsigned)h->status_flags);
      fflush(stdout);
      ++got;
    }
    dds_return_loan(rd, samples, n);
  }
  dds_delete(pp);
  if (got < count) {
    fprintf(stderr, "cyclone: timeout after %d of %d heading samples\n", got, count);
    return 1;
  }
  return 0;
}
