#include "robot_agent/frame_source.hpp"

#include <cstdio>
#include <utility>

#include "robot_agent/replay_source.hpp"
#include "robot_agent/sim_source.hpp"
#include "robot_agent/usb/dp200_source.hpp"
#include "robot_agent/usb/libusb_transport.hpp"
#include "robot_agent/usb/usb_source_spec.hpp"

namespace sightline::agent {

SourceOpenResult OpenFrameSource(const SourceOptions& options) {
  SourceOpenResult result;
  const auto usage = [&](std::string message) {
    result.error = std::move(message);
    result.usage_error = true;
    return std::move(result);
  };
  if (options.spec == "sim" || options.spec == "sim-loop") {
    if (options.sensor) return usage("--sensor applies to --source replay:DIR only");
    result.source = std::make_unique<SimSource>(options.max_frames, options.start_index,
                                                /*ping_pong=*/options.spec == "sim-loop");
    return result;
  }
  if (usb::IsUsbSpec(options.spec)) {
    if (options.sensor) return usage("--sensor applies to --source replay:DIR only");
    const usb::UsbSpecResult spec = usb::ParseUsbSpec(options.spec);
    if (!spec.ok()) return usage(spec.error);
    usb::LibusbConfig transport;
    transport.selector = spec.selector;
    transport.log = options.log;
    usb::Dp200SourceConfig config;
    config.spec = options.spec;
    config.settings = options.dp200;
    // --frames counts all frames of the spool; a live source has no index to resume at.
    if (options.max_frames > 0)
      config.max_frames =
          options.max_frames > options.start_index ? options.max_frames - options.start_index : -1;
    usb::Dp200Source::OpenResult opened = usb::Dp200Source::Open(
        std::make_unique<usb::LibusbTransport>(std::move(transport)), std::move(config));
    if (!opened.ok()) {
      result.error = opened.error;
      return result;
    }
    result.source = std::move(opened.source);
    return result;
  }
  if (options.spec.rfind("replay:", 0) != 0)
    return usage("--source: expected sim, replay:DIR or usb[:VID:PID], got '" + options.spec + "'");
  const std::string folder = options.spec.substr(7);
  if (folder.empty()) return usage("--source replay:DIR: the directory is missing");
  io::DatasetOpenResult opened = io::OpenDataset(folder, options.sensor.value_or(""));
  if (!opened.ok()) {
    result.error = opened.error;
    return result;
  }
  for (const std::string& note : opened.notes)
    std::fprintf(stderr, "sightline-agent: %s\n", note.c_str());
  result.source = std::make_unique<ReplaySource>(std::move(*opened.reader), options.spec,
                                                 options.max_frames, options.start_index);
  return result;
}

}  // namespace sightline::agent
