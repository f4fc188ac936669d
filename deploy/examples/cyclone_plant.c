/* A plant's program in C against Eclipse Cyclone DDS: it sends one job to `sprayplan serve`,
 * follows it and prints the guns of its result (deploy/README.md, "Another vendor").
 * The types come from sprayplan's idl/sprayplan.idl: `idlc sprayplan.idl` gives sprayplan.{c,h}.
 *
 *   cc -o cyclone_plant cyclone_plant.c sprayplan.c -lddsc
 *   CYCLONEDDS_URI=file:///etc/sprayplan/cyclone-localhost.xml ./cyclone_plant 7 > guns.csv
 *
 * The workpiece is a 200 × 100 mm plate of 4 mm triangles, made here; a plant sends its part's
 * mesh in mm the same way (vertices row-major x, y, z; faces counter-clockwise from the coated
 * side). Built with the project (cyclone/CMakeLists.txt) so that it keeps compiling. */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sprayplan.h"

enum { NX = 51, NY = 26 }; /* vertices along x and y */

int main(int argc, char** argv) {
  const dds_domainid_t domain = argc > 1 ? (dds_domainid_t)atoi(argv[1]) : 0;
  const char* job_id = argc > 2 ? argv[2] : "plant-plate-1";
  const char* options = argc > 3 ? argv[3] : "{\"patches\": 2}";

  static double vertices[NX * NY * 3];
  static int32_t faces[(NX - 1) * (NY - 1) * 6];
  size_t nv = 0, nf = 0;
  for (int j = 0; j < NY; ++j)
    for (int i = 0; i < NX; ++i) {
      vertices[nv++] = 4.0 * i - 100;
      vertices[nv++] = 4.0 * j - 50;
      vertices[nv++] = 0;
    }
  for (int j = 0; j + 1 < NY; ++j)
    for (int i = 0; i + 1 < NX; ++i) {
      const int32_t a = j * NX + i, b = a + 1, c = a + NX, d = c + 1;
      faces[nf++] = a, faces[nf++] = b, faces[nf++] = d; /* normal +z: coated from above */
      faces[nf++] = a, faces[nf++] = d, faces[nf++] = c;
    }

  /* The domain's configuration: CYCLONEDDS_URI (NULL here), e.g. the loopback-only file. */
  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(participant));
    return 1;
  }
  const dds_entity_t request_t =
      dds_create_topic(participant, &sprayplan_dds_JobRequest_desc, "sprayplan/job_request", NULL, NULL);
  const dds_entity_t progress_t =
      dds_create_topic(participant, &sprayplan_dds_JobProgress_desc, "sprayplan/job_progress", NULL, NULL);
  const dds_entity_t result_t =
      dds_create_topic(participant, &sprayplan_dds_JobResult_desc, "sprayplan/job_result", NULL, NULL);

  /* The service's QoS on these topics: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1. */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(5));
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t progress_r = dds_create_reader(participant, progress_t, qos, NULL);
  const dds_entity_t result_r = dds_create_reader(participant, result_t, qos, NULL);
  const dds_entity_t request_w = dds_create_writer(participant, request_t, qos, NULL);
  dds_delete_qos(qos);

  sprayplan_dds_JobRequest request;
  memset(&request, 0, sizeof request);
  request.job_id = (char*)job_id;
  request.protocol_version = 1;
  request.workpiece.vertices._length = request.workpiece.vertices._maximum = (uint32_t)nv;
  request.workpiece.vertices._buffer = vertices;
  request.workpiece.faces._length = request.workpiece.faces._maximum = (uint32_t)nf;
  request.workpiece.faces._buffer = faces;
  request.options_json = (char*)options; /* plan's long option names, --config's schema */
  request.client = "cyclone_plant.c";
  if (dds_write(request_w, &request) != DDS_RETCODE_OK) return 1;

  /* Progress until the result comes (it is durable: a late reader still gets it). */
  for (int round = 0; round < 20 * 600; ++round) {
    void* samples[8] = {NULL};
    dds_sample_info_t infos[8];
    int n = dds_take(progress_r, samples, infos, 8, 8);
    for (int k = 0; k < n; ++k) {
      const sprayplan_dds_JobProgress* p = samples[k];
      if (infos[k].valid_data && strcmp(p->job_id, job_id) == 0)
        fprintf(stderr, "%s: state %d, %s, patches %u/%u %s\n", p->job_id, (int)p->state, p->phase, p->patches_done,
                p->patches_total, p->message);
    }
    if (n > 0) dds_return_loan(progress_r, samples, n);

    samples[0] = NULL;
    n = dds_take(result_r, samples, infos, 8, 8);
    int done = -1;
    for (int k = 0; k < n && done < 0; ++k) {
      const sprayplan_dds_JobResult* r = samples[k];
      if (!infos[k].valid_data || strcmp(r->job_id, job_id) != 0) continue;
      if (r->state == sprayplan_dds_SERVICE_SUCCEEDED) {
        fputs(r->guns_csv, stdout);
        done = 0;
      } else {
        fprintf(stderr, "%s: %s\n", job_id, r->message);
        done = 2;
      }
    }
    if (n > 0) dds_return_loan(result_r, samples, n);
    if (done >= 0) {
      dds_delete(participant);
      return done;
    }
    dds_sleepfor(DDS_MSECS(50));
  }
  fprintf(stderr, "%s: no result within 10 minutes\n", job_id);
  dds_delete(participant);
  return 3;
}
