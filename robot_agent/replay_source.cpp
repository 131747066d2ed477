#include "robot_agent/replay_source.hpp"

#include <algorithm>
#include <utility>

namespace sightline::agent {

ReplaySource::ReplaySource(io::DatasetReader reader, std::string spec, int max_frames,
                           int start_index)
    : reader_(std::move(reader)), spec_(std::move(spec)) {
  frame_count_ = max_frames > 0 ? std::min(max_frames, reader_.FrameCount()) : reader_.FrameCount();
  next_ = std::clamp(start_index, 0, frame_count_);
}

SourceFrame ReplaySource::Next() {
  SourceFrame frame;
  // A damaged file is one frame the sensor did not deliver, not the end of the recording.
  for (; next_ < frame_count_; ++next_) {
    io::FrameLoadResult loaded = reader_.LoadFrame(next_);
    if (loaded.ok()) {
      ++next_;
      frame.image = std::move(loaded.image);
      return frame;
    }
    frame.skipped.push_back("frame " + std::to_string(next_) + ": " + loaded.error);
  }
  return frame;
}

double ReplaySource::NativeRateHz() const {
  const std::vector<double>& stamps = reader_.TimestampsS();
  if (stamps.size() < 2 || !(stamps.back() > stamps.front())) return 0;
  return static_cast<double>(stamps.size() - 1) / (stamps.back() - stamps.front());
}

}  // namespace sightline::agent
