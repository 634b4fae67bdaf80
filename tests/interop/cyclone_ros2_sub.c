/* A Cyclone DDS C subscriber of the ROS 2 topics (--ros2), built with Cyclone's idlc from the ROS 2
 * IDL that idl/ros2 generates (rosidl translate of the .msg definitions): what a ROS 2 node on
 * rmw_cyclonedds_cpp, ROS 2's other RMW, would see. It registers the ROS 2 wire type names
 * (PKG::msg::dds_::NAME_), not idlc's own (PKG::msg::NAME).
 *   cyclone_ros2_sub PREFIX COUNT TIMEOUT_S
 * Reads PREFIX/imu (sensor_msgs/Imu), PREFIX/mag (sensor_msgs/MagneticField) and PREFIX/heading
 * (geometry_msgs/Vector3Stamped), e.g. PREFIX rt/ecompass. Prints one line per sample:
 *   imu SEC NANOSEC FRAME qx qy qz qw oc0 oc4 oc8 wx wy wz wc0 ax ay az ac0
 *   mag SEC NANOSEC FRAME bx by bz mc0
 *   heading SEC NANOSEC FRAME x y z
 * and exits 0 once it has COUNT of each, 1 on timeout. Domain from ECOMPASS_DOMAIN (default 0). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "geometry_msgs/msg/Vector3Stamped.h"
#include "sensor_msgs/msg/Imu.h"
#include "sensor_msgs/msg/MagneticField.h"

enum { kImu, kMag, kHeading, kTopics };

/* idlc's descriptor under another type name (its members are const: copied bytewise). Kept for
 * the life of the process, as the topic refers to it. */
static dds_topic_descriptor_t* renamed(const dds_topic_descriptor_t* idlc_desc,
                                       const char* wire_name) {
  dds_topic_descriptor_t* d = malloc(sizeof *d);
  if (d == NULL) abort();
  memcpy(d, idlc_desc, sizeof *d);
  d->m_typename = wire_name;
  return d;
}

static dds_entity_t reader(dds_entity_t pp, const dds_topic_descriptor_t* idlc_desc,
                           const char* wire_name, const char* prefix, const char* name) {
  dds_topic_descriptor_t* ros_desc = renamed(idlc_desc, wire_name);
  char topic_name[256];
  snprintf(topic_name, sizeof topic_name, "%s/%s", prefix, name);
  dds_entity_t tp = dds_create_topic(pp, ros_desc, topic_name, NULL, NULL);
  if (tp < 0) {
    fprintf(stderr, "cyclone: create_topic %s: %s\n", topic_name, dds_strretcode(-tp));
    return tp;
  }
  /* A ROS 2 subscription's default QoS: reliable, volatile, keep last. */
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
  dds_entity_t rd = dds_create_reader(pp, tp, q, NULL);
  dds_delete_qos(q);
  if (rd < 0) fprintf(stderr, "cyclone: create_reader %s: %s\n", topic_name, dds_strretcode(-rd));
  return rd;
}

static void print_sample(int topic, const void* s) {
  if (topic == kImu) {
    const sensor_msgs_msg_Imu* m = (const sensor_msgs_msg_Imu*)s;
    printf(
        "imu %d %u %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g "
        "%.17g %.17g %.17g\n",
        m->header.stamp.sec, m->header.stamp.nanosec, m->header.frame_id, m->orientation.x,
        m->orientation.y, m->orientation.z, m->orientation.w, m->orientation_covariance[0],
        m->orientation_covariance[4], m->orientation_covariance[8], m->angular_velocity.x,
        m->angular_velocity.y, m->angular_velocity.z, m->angular_velocity_covariance[0],
        m->linear_acceleration.x, m->linear_acceleration.y, m->linear_acceleration.z,
        m->linear_acceleration_covariance[0]);
  } else if (topic == kMag) {
    const sensor_msgs_msg_MagneticField* m = (const sensor_msgs_msg_MagneticField*)s;
    printf("mag %d %u %s %.17g %.17g %.17g %.17g\n", m->header.stamp.sec, m->header.stamp.nanosec,
           m->header.frame_id, m->magnetic_field.x, m->magnetic_field.y, m->magnetic_field.z,
           m->magnetic_field_covariance[0]);
  } else {
    const geometry_msgs_msg_Vector3Stamped* m = (const geometry_msgs_msg_Vector3Stamped*)s;
    printf("heading %d %u %s %.17g %.17g %.17g\n", m->header.stamp.sec, m->header.stamp.nanosec,
           m->header.frame_id, m->vector.x, m->vector.y, m->vector.z);
  }
}

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    fprintf(stderr, "usage: %s PREFIX COUNT TIMEOUT_S [SKIP]\n", argv[0]);
    return 2;
  }
  const char* prefix = argv[1];
  const int count = atoi(argv[2]);
  // The first SKIP samples of each topic are taken unprinted: a test comparing against another
  // subscriber that may have joined later asks for samples that one surely has.
  const int skip = argc == 5 ? atoi(argv[4]) : 0;
  const dds_time_t deadline = dds_time() + DDS_SECS(atoi(argv[3]));
  const char* dom = getenv("ECOMPASS_DOMAIN");
  dds_entity_t pp = dds_create_participant(dom ? (dds_domainid_t)atoi(dom) : 0, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "cyclone: create_participant: %s\n", dds_strretcode(-pp));
    return 1;
  }
  dds_entity_t rd[kTopics] = {
      reader(pp, &sensor_msgs_msg_Imu_desc, "sensor_msgs::msg::dds_::Imu_", prefix, "imu"),
      reader(pp, &sensor_msgs_msg_MagneticField_desc, "sensor_msgs::msg::dds_::MagneticField_",
             prefix, "mag"),
      reader(pp, &geometry_msgs_msg_Vector3Stamped_desc,
             "geometry_msgs::msg::dds_::Vector3Stamped_", prefix, "heading")};
  for (int t = 0; t < kTopics; ++t) {
    if (rd[t] < 0) return 1;
  }
  printf("cyclone subscribed\n");
  fflush(stdout);
  int got[kTopics] = {0, 0, 0};
  int skipped[kTopics] = {0, 0, 0};
  while (dds_time() < deadline &&
         (got[kImu] < count || got[kMag] < count || got[kHeading] < count)) {
    int any = 0;
    for (int t = 0; t < kTopics; ++t) {
      void* samples[1] = {NULL};
      dds_sample_info_t infos[1];
      dds_return_t n = dds_take(rd[t], samples, infos, 1, 1);
      if (n <= 0) continue;
      any = 1;
      if (infos[0].valid_data && skipped[t] < skip) {
        ++skipped[t];
      } else if (infos[0].valid_data && got[t] < count) {
        print_sample(t, samples[0]);
        ++got[t];
      }
      dds_return_loan(rd[t], samples, n);
    }
    fflush(stdout);
    if (!any) dds_sleepfor(DDS_MSECS(5));
  }
  dds_delete(pp);
  if (got[kImu] < count || got[kMag] < count || got[kHeading] < count) {
    fprintf(stderr, "cyclone: timeout with imu %d, mag %d, heading %d of %d\n", got[kImu],
            got[kMag], got[kHeading], count);
    return 1;
  }
  return 0;
}
