#pragma once
// `--source replay:DIR`: the frames of a TUM-layout dataset folder (io/dataset.hpp), with the
// sensor from DIR/sensor.json or from --sensor FILE|PRESET.
#include <string>

#include "io/dataset.hpp"
#include "robot_agent/frame_source.hpp"

namespace sightline::agent {

class ReplaySource : public FrameSource {
 public:
  // `reader` is an opened dataset; max_frames > 0 limits it; start_index skips frames.
  ReplaySource(io::DatasetReader reader, std::string spec, int max_frames, int start_index);

  const io::SensorDescription& Sensor() const override { return reader_.Sensor(); }
  int FrameCount() const override { return frame_count_; }
  int NextIndex() const override { return next_; }
  SourceFrame Next() override;
  double NativeRateHz() const override;
  const std::string& Spec() const override { return spec_; }

 private:
  io::DatasetReader reader_;
  std::string spec_;
  int frame_count_ = 0;
  int next_ = 0;
};

}  // namespace sightline::agent
