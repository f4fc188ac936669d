// The job service's journal (idl/job_journal.h): what a restart reads back is what was written,
// bit for bit, and a damaged or half-written entry is skipped, never trusted.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "cli_runner.h"
#include "job_journal.h"

namespace sprayplan::dist {
namespace {

JobRequest request(const std::string& id) {
  JobRequest r;
  r.job_id = id;
  r.client = "test";
  r.options_json = R"({"patches": "4", "gun-spacing": "6"})";
  r.workpiece.vertices.resize(4, 3);
  r.workpiece.vertices << 0, 0, 0, 100, 0, 0, 100, 50, 0, 0, 50, 0.1 + 1e-15;
  r.workpiece.faces.resize(2, 3);
  r.workpiece.faces << 0, 1, 2, 0, 2, 3;
  r.workpiece.vertex_target_mm = Eigen::Vector4d(0.02, 0.021, 0.022, 1.0 / 3);
  return r;
}

PatchResult result(const std::string& job, int patch) {
  PatchResult r;
  r.job_id = job;
  r.patch_id = patch;
  r.worker_id = "w";
  r.gun_ids = {3, 5};
  r.distance_mm = Eigen::Vector2d(41.123456789012345, 50);
  r.time_s = Eigen::Vector2d(0.1, 1.0 / 7);
  r.sample_ids = {1};
  r.weight = Eigen::VectorXd::Constant(1, 1.5);
  r.iterations = {3, 4};
  r.objective = 1e-7;
  return r;
}

TEST(Journal, JobIdsNameFoldersSafely) {
  std::string why;
  EXPECT_TRUE(valid_service_job_id("cell7-door_2.left", &why));
  EXPECT_FALSE(valid_service_job_id("", &why));
  EXPECT_FALSE(valid_service_job_id("../etc", &why));
  EXPECT_FALSE(valid_service_job_id(".hidden", &why));
  EXPECT_FALSE(valid_service_job_id("a/b", &why));
  EXPECT_FALSE(valid_service_job_id("a~b", &why));  // '~' separates the content hash
  EXPECT_FALSE(valid_service_job_id(std::string(201, 'a'), &why));
  EXPECT_NE(why.find("200"), std::string::npos) << why;
}

TEST(Journal, WhatIsWrittenIsReadBackBitForBitInAcceptanceOrder) {
  const std::string dir = test::scratch_dir("journal-roundtrip");
  {
    JobJournal j(dir);
    j.accept(request("second"), 7);
    j.accept(request("first"), 3);
    j.set_state("first", ServiceState::kRunning, "");
    j.add_patch("first", result("first~00ab", 2));
    j.add_patch("first", result("first~00ab", 0));
    j.set_state("second", ServiceState::kFailed, "bad request: no");
    EXPECT_TRUE(j.exists("first"));
    EXPECT_FALSE(j.exists("third"));
  }
  JobJournal j(dir);  // as after a restart
  const std::vector<JournalEntry> all = j.load();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].request.job_id, "first");
  EXPECT_EQ(all[0].seq, 3);
  EXPECT_EQ(all[0].state, ServiceState::kRunning);
  EXPECT_EQ(all[1].state, ServiceState::kFailed);
  EXPECT_EQ(all[1].message, "bad request: no");
  const JobRequest want = request("first");
  EXPECT_EQ(all[0].request.workpiece.vertices, want.workpiece.vertices);  // exact, not printed digits
  EXPECT_EQ(all[0].request.workpiece.faces, want.workpiece.faces);
  EXPECT_EQ(all[0].request.workpiece.vertex_target_mm, want.workpiece.vertex_target_mm);
  EXPECT_EQ(all[0].request.options_json, want.options_json);
  const std::map<int, PatchResult> p = j.patches("first");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p.at(2).distance_mm, result("x", 2).distance_mm);
  EXPECT_EQ(p.at(2).time_s, result("x", 2).time_s);
  EXPECT_EQ(p.at(2).job_id, "first~00ab");
  EXPECT_EQ(p.at(0).gun_ids, (std::vector<Index>{3, 5}));
}

TEST(Journal, DamagedOrHalfWrittenEntriesAreSkipped) {
  const std::string dir = test::scratch_dir("journal-damaged");
  JobJournal j(dir);
  j.accept(request("good"), 1);
  j.accept(request("torn"), 2);
  j.add_patch("good", result("good~1", 0));
  j.add_patch("good", result("good~1", 1));
  // A request killed before its state file was written is not accepted.
  std::filesystem::remove(dir + "/jobs/torn/state.json");
  // A truncated patch file and a damaged workpiece.
  const std::string patch = dir + "/jobs/good/patches/1.cdr";
  const auto size = std::filesystem::file_size(patch);
  std::filesystem::resize_file(patch, size / 2);
  j.accept(request("broken"), 3);
  std::ofstream(dir + "/jobs/broken/workpiece.bin", std::ios::trunc) << "not a mesh";
  const std::vector<JournalEntry> all = j.load();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].request.job_id, "good");
  const std::map<int, PatchResult> p = j.patches("good");
  EXPECT_EQ(p.size(), 1u);
  EXPECT_EQ(p.count(0), 1u);
}

}  // namespace
}  // namespace sprayplan::dist
