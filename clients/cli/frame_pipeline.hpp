#pragma once
// The per-frame work of `sightline track` before registration: load a dataset frame, filter it
// (core::FrameFilter: range correction, paper §2.2, and the optional median, §2.3, as the agent
// does on the robot) and prepare it for the tracker
// (core::Tracker::Prepare: pyramid, normals, sigma). Frames come out in order. With
// `background`, this runs on a second thread one frame ahead of the caller, so that preparing
// frame i+1 overlaps registering frame i (the second core); every step is a pure function of the
// frames, so the results are identical either way.
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/frame_filter.hpp"
#include "core/tracker.hpp"
#include "io/dataset.hpp"

namespace sightline::cli {

struct PipelineFrame {
  core::RangeImage image;  // filtered: what is meshed
  core::PreparedFrame prepared;
  double prepare_ms = 0;      // wall time of correction, filter and preparation (loading excluded)
  double prepare_cpu_ms = 0;  // the preparing thread's CPU time for it
  std::string error;          // the frame could not be loaded (the frames after it still come)
};

class FramePipeline {
 public:
  FramePipeline(const io::DatasetReader& reader, int frames, const core::NoiseModel& noise,
                const core::FrameFilterConfig& filter, const core::Tracker& tracker,
                bool background);
  ~FramePipeline();
  FramePipeline(const FramePipeline&) = delete;
  FramePipeline& operator=(const FramePipeline&) = delete;

  // The next frame, or nullopt after the last one. A frame that fails to load comes with its
  // error and no image; the caller decides whether to go on.
  std::optional<PipelineFrame> Next();

 private:
  PipelineFrame Produce(int index);
  void RunBackground();

  static constexpr size_t kAhead = 2;  // frames prepared ahead at most (each up to ~10 MB)
  const io::DatasetReader& reader_;
  const int frames_;
  core::FrameFilter filter_;
  const core::Tracker& tracker_;
  int next_ = 0;  // foreground: the next frame to produce
  // Background only.
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<PipelineFrame> ready_;
  bool done_ = false;  // the producer has queued its last frame
  bool stop_ = false;  // the consumer is gone
  std::thread worker_;
};

}  // namespace sightline::cli
