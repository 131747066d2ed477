// dp200_emulator: runs a command (the agent) against an emulated DP200 that streams the
// simulated robot run (robot_agent/sim_source.hpp, the same frames as --source sim) through our
// USB protocol, and can pull the cable mid-stream and plug it back in.
//   dp200_emulator [--fps F] [--unplug-after N] [--down-ms MS] -- COMMAND [ARGS...]
// Run it under umockdev-wrapper; the command inherits libumockdev-preload, so its libusb sees
// the emulated device. The emulator's exit status is the command's.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "robot_agent/sim_source.hpp"
#include "tests/integration/usb/emulated_dp200.hpp"

extern char** environ;

namespace {

using namespace sightline::agent;
using sightline::agent::usb::testing::EmulatedDp200;

// The simulated run as the device's payloads: raw range = r / (c / 2f) * 65536, intensity as
// u16; the run starts over when it is exhausted.
class SimPayloads {
 public:
  std::vector<uint8_t> operator()(uint64_t /*index*/, uint32_t modulation_frequency_hz) {
    if (!source_ || source_->NextIndex() >= source_->FrameCount())
      source_ = std::make_unique<SimSource>(/*max_frames=*/0, /*start_index=*/0);
    const SourceFrame frame = source_->Next();
    const sightline::core::RangeImage& image = *frame.image;
    const double raw_per_m = 65536.0 / usb::UnambiguousRangeM(modulation_frequency_hz);
    std::vector<uint8_t> payload;
    payload.reserve(image.range_m.size() * usb::kBytesPerPixel);
    for (size_t i = 0; i < image.range_m.size(); ++i) {
      const float r = image.range_m[i];
      const uint16_t raw =
          std::isfinite(r)
              ? static_cast<uint16_t>(std::clamp(std::lround(r * raw_per_m), 0l, 65534l))
              : usb::kRawRangeInvalid;
      const uint16_t a =
          static_cast<uint16_t>(std::clamp(std::lround(image.intensity[i]), 0l, 65535l));
      payload.insert(payload.end(), {static_cast<uint8_t>(raw), static_cast<uint8_t>(raw >> 8),
                                     static_cast<uint8_t>(a), static_cast<uint8_t>(a >> 8)});
    }
    return payload;
  }

 private:
  std::shared_ptr<SimSource> source_;
};

int Usage() {
  std::fprintf(stderr,
               "usage: dp200_emulator [--fps F] [--unplug-after N] [--down-ms MS] -- COMMAND...\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  double fps = 10;
  int unplug_after = 0;  // frames; 0: never
  int down_ms = 1000;
  int i = 1;
  for (; i < argc && std::strcmp(argv[i], "--") != 0; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return Usage();
    if (flag == "--fps")
      fps = std::atof(argv[++i]);
    else if (flag == "--unplug-after")
      unplug_after = std::atoi(argv[++i]);
    else if (flag == "--down-ms")
      down_ms = std::atoi(argv[++i]);
    else
      return Usage();
  }
  if (i + 1 >= argc || !(fps > 0)) return Usage();
  char** command = argv + i + 1;

  UMockdevTestbed* testbed = umockdev_testbed_new();  // sets $UMOCKDEV_DIR for the child
  // The uevents for unplug and replug are looked up in the emulated /sys: this process must
  // run under the preload library too.
  if (!umockdev_in_mock_environment()) {
    std::fprintf(stderr, "dp200_emulator: run me under umockdev-wrapper\n");
    return 2;
  }
  UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
  EmulatedDp200::Options options;
  // The simulated DP200's camera: fx = 61.5 px over 64 px, so FOV = 2 atan(32 / 61.5).
  options.fov_h_microrad = options.fov_v_microrad =
      static_cast<uint32_t>(std::lround(2 * std::atan(32 / 61.5) * 1e6));
  options.frame_period = std::chrono::microseconds(std::lround(1e6 / fps));
  options.payload = SimPayloads();
  EmulatedDp200 device(options);
  std::string error;
  if (!usb::testing::AddEmulatedDp200(testbed, handler, &device, &error)) {
    std::fprintf(stderr, "dp200_emulator: %s\n", error.c_str());
    return 1;
  }

  // The child's environment: ours plus the preload library (execve: no setenv after fork).
  std::vector<std::string> env_strings;
  bool preloaded = false;
  for (char** e = environ; *e; ++e) {
    env_strings.emplace_back(*e);
    preloaded |= std::strncmp(*e, "LD_PRELOAD=", 11) == 0 && std::strstr(*e, "libumockdev-preload");
  }
  if (!preloaded) env_strings.push_back("LD_PRELOAD=libumockdev-preload.so.0");
  std::vector<char*> envp;
  for (std::string& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);

  const pid_t child = fork();
  if (child < 0) {
    std::perror("dp200_emulator: fork");
    return 1;
  }
  if (child == 0) {
    execvpe(command[0], command, envp.data());
    std::perror("dp200_emulator: exec");
    _exit(127);
  }
  // Unplugged once, after `unplug_after` frames, for `down_ms`; the child is watched throughout.
  enum class Cable { kIn, kOut, kBackIn } cable = Cable::kIn;
  std::chrono::steady_clock::time_point replug_at;
  int status = 0;
  while (waitpid(child, &status, WNOHANG) == 0) {
    if (cable == Cable::kIn && unplug_after > 0 && device.FramesSent() >= unplug_after) {
      std::fprintf(stderr, "dp200_emulator: unplugging after %d frames\n", device.FramesSent());
      usb::testing::PullCable(testbed, &device);
      cable = Cable::kOut;
      replug_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(down_ms);
    } else if (cable == Cable::kOut && std::chrono::steady_clock::now() >= replug_at) {
      usb::testing::PlugIn(testbed, &device);
      cable = Cable::kBackIn;
      std::fprintf(stderr, "dp200_emulator: plugged back in after %d ms\n", down_ms);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::fprintf(stderr, "dp200_emulator: %d frames sent\n", device.FramesSent());
  umockdev_testbed_detach_ioctl(testbed, usb::testing::kDevNode, nullptr);
  g_object_unref(handler);
  g_object_unref(testbed);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}
