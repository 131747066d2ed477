#include "clients/cli/frame_pipeline.hpp"

#include <chrono>

#include "clients/cli/thread_clock.hpp"

namespace sightline::cli {

FramePipeline::FramePipeline(const io::DatasetReader& reader, int frames,
                             const core::NoiseModel& noise, const core::FrameFilterConfig& filter,
                             const core::Tracker& tracker, bool background)
    : reader_(reader), frames_(frames), filter_(filter, noise), tracker_(tracker) {
  if (background) worker_ = std::thread([this] { RunBackground(); });
}

FramePipeline::~FramePipeline() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  worker_.join();
}

PipelineFrame FramePipeline::Produce(int index) {
  PipelineFrame out;
  io::FrameLoadResult loaded = reader_.LoadFrame(index);
  if (!loaded.ok()) {
    out.error = loaded.error;
    return out;
  }
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start_ms = ThreadCpuMs();
  out.image = filter_.Apply(loaded.image).image;
  out.prepared = tracker_.Prepare(out.image);
  out.prepare_ms = MsSince(start);
  out.prepare_cpu_ms = ThreadCpuMs() - cpu_start_ms;
  return out;
}

void FramePipeline::RunBackground() {
  for (int i = 0; i < frames_; ++i) {
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [this] { return stop_ || ready_.size() < kAhead; });
      if (stop_) return;
    }
    PipelineFrame frame = Produce(i);
    {
      std::lock_guard lock(mutex_);
      ready_.push_back(std::move(frame));
    }
    changed_.notify_all();
  }
  {
    std::lock_guard lock(mutex_);
    done_ = true;
  }
  changed_.notify_all();
}

std::optional<PipelineFrame> FramePipeline::Next() {
  std::optional<PipelineFrame> out;
  if (!worker_.joinable()) {
    if (next_ >= frames_) return std::nullopt;
    out = Produce(next_++);
  } else {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return done_ || !ready_.empty(); });
    if (ready_.empty()) return std::nullopt;
    out = std::move(ready_.front());
    ready_.pop_front();
    lock.unlock();
    changed_.notify_all();
  }
  return out;
}

}  // namespace sightline::cli
