// Sky probe files: see probe_image.h.
#include "patina/skyprobe/probe_image.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <system_error>

namespace patina::skyprobe {
namespace {

std::string pixelText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace

protocol::StatusOr<ProbeImage> readProbeImage(const std::filesystem::path& file, std::size_t max_pixels,
                                              const std::string& shown_name) {
  const std::string name = shown_name.empty() ? file.string() : shown_name;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return protocol::notFound(name + ": sky probe not found");
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) {
    // OpenImageIO's message names the path it opened: show the name the caller gave instead.
    std::string why = OIIO::geterror();
    for (std::size_t at = why.find(file.string()); !file.empty() && at != std::string::npos;
         at = why.find(file.string(), at + name.size()))
      why.replace(at, file.string().size(), name);
    return protocol::unsupported(name + ": not a readable image (" + why + ")");
  }
  const OIIO::ImageSpec spec = in->spec();
  const std::string size = std::to_string(spec.width) + "x" + std::to_string(spec.height);
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
    return protocol::invalidArgument(name + ": sky probe has no pixels");
  }
  if (spec.depth > 1) return protocol::invalidArgument(name + ": sky probe is a volume image (depth > 1)");
  if (spec.width != 2 * spec.height) {
    return protocol::invalidArgument(name + ": sky probe is " + size +
                                     "; a latitude-longitude probe is twice as wide as it is high (2:1)");
  }
  if (spec.height < 8) {
    return protocol::invalidArgument(name + ": sky probe is " + size + "; at least 16x8 pixels are needed");
  }
  if (std::size_t(spec.width) * std::size_t(spec.height) > max_pixels) {
    return protocol::invalidArgument(name + ": sky probe is " + size + ", over the limit of " +
                                     std::to_string(max_pixels) + " pixels");
  }
  if (spec.nchannels == 2) {
    return protocol::invalidArgument(name + ": sky probe has 2 channels; expected 1 (grey) or at least 3 (RGB)");
  }
  const auto base = spec.format.basetype;
  if (base != OIIO::TypeDesc::FLOAT && base != OIIO::TypeDesc::HALF && base != OIIO::TypeDesc::DOUBLE) {
    return protocol::invalidArgument(name + ": sky probe has " + std::string(spec.format.c_str()) +
                                     " pixels; a probe must be HDR (floating point: OpenEXR, Radiance .hdr)");
  }
  const int channels = std::min(spec.nchannels, 3);
  std::vector<float> pixels(std::size_t(spec.width) * std::size_t(spec.height) * std::size_t(channels));
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, pixels.data())) {
    return protocol::invalidArgument(name + ": cannot decode the sky probe (" + in->geterror() + ")");
  }
  in->close();
  ProbeImage probe;
  probe.width = spec.width;
  probe.height = spec.height;
  probe.source = name;
  probe.rgb.resize(std::size_t(spec.width) * std::size_t(spec.height) * 3);
  for (std::size_t i = 0; i < std::size_t(spec.width) * std::size_t(spec.height); ++i) {
    for (int c = 0; c < channels; ++c) {
      const float v = pixels[i * std::size_t(channels) + std::size_t(c)];
      if (!std::isfinite(v) || v < 0.0f) {
        std::string message = name;
        message.append(": sky probe pixel (")
            .append(std::to_string(i % std::size_t(spec.width)))
            .append(", ")
            .append(std::to_string(i / std::size_t(spec.width)))
            .append(") channel ")
            .append(std::to_string(c))
            .append(" ");
        if (std::isnan(v)) message.append("is NaN");
        else if (std::isinf(v)) message.append("is infinite");
        else message.append("is negative (").append(pixelText(v)).append(")");
        message.append("; radiance must be finite and >= 0");
        return protocol::invalidArgument(message);
      }
    }
    for (int c = 0; c < 3; ++c)
      probe.rgb[i * 3 + std::size_t(c)] = pixels[i * std::size_t(channels) + std::size_t(channels == 1 ? 0 : c)];
  }
  return probe;
}

}  // namespace patina::skyprobe
