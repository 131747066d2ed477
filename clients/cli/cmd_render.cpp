// sightline render: an image of a session's map mesh, as a PNG.
#include <cstdio>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/map_fetch.hpp"
#include "core/map_raster.hpp"
#include "io/png_rgb.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kRenderFlags[] = {
    {"o", "FILE", "output PNG file (required)"},
    {"width", "PX", "image width in pixels, 64..8000 (default 1024)"},
    {"height", "PX", "image height in pixels, 64..8000 (default 768)"},
    {"decimate", "N", "render about 1/N of the triangles (default 1)"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintRenderUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline render NAME -o MAP.png [--width PX] [--height PX] "
               "[--decimate N] [--server HOST:PORT] [--deadline-ms MS]\n"
               "The map mesh of session NAME in perspective, from above and behind its centre: "
               "z-buffered, shaded by\nthe angle to the light, tinted by height.\n\n%s",
               FormatFlagHelp(kRenderFlags).c_str());
}

}  // namespace

int RunRender(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kRenderFlags);
  if (flags.help) {
    PrintRenderUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"render"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  if (!flags.Has("o")) return report.Usage("-o FILE is required");
  const std::string& path = flags.values.find("o")->second;
  int width = 1024, height = 768, decimate = 1;
  if (std::string error = GetInt(flags, "width", 1024, 64, 8000, &width); !error.empty())
    return report.Usage(error);
  if (std::string error = GetInt(flags, "height", 768, 64, 8000, &height); !error.empty())
    return report.Usage(error);
  if (std::string error = GetInt(flags, "decimate", 1, 1, 1000, &decimate); !error.empty())
    return report.Usage(error);
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  v1::MeshRequest request;
  request.set_session(name);
  request.set_decimate(static_cast<uint32_t>(decimate));
  core::TriangleMesh mesh;
  int chunks = 0;
  if (const std::string error = client::FetchMesh(options, request, &mesh, &chunks); !error.empty())
    return report.Failure(error);
  if (mesh.triangles.empty()) return report.Failure("session '" + name + "' has no mesh yet");
  const core::RgbImage image = core::RenderMesh(mesh, width, height);
  if (const std::string error = io::WritePngRgb(path, image); !error.empty())
    return report.Failure(error);
  std::printf("render: wrote %s (%dx%d px, %zu triangles)\n", path.c_str(), image.width,
              image.height, mesh.triangles.size());
  return kExitOk;
}

}  // namespace sightline::cli
