#include "color/photo_image.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <system_error>

namespace patina::bake::color {
namespace {

bool swapsAxes(int orientation) { return orientation >= 5 && orientation <= 8; }

}  // namespace

protocol::StatusOr<std::array<int, 2>> readPhotoSize(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return protocol::notFound(file.string() + ": photo not found");
  }
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) {
    return protocol::unsupported(file.string() + ": not a readable image (" + OIIO::geterror() + ")");
  }
  const OIIO::ImageSpec& spec = in->spec();
  int orientation = spec.get_int_attribute("Orientation", 1);
  std::array<int, 2> size{spec.width, spec.height};
  if (swapsAxes(orientation)) std::swap(size[0], size[1]);
  in->close();
  return size;
}

protocol::StatusOr<PhotoImage> readPhoto(const std::filesystem::path& file, std::size_t max_pixels) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return protocol::notFound(file.string() + ": photo not found");
  }
  // Keep alpha unassociated: the stencil reads alpha, and colour must not be premultiplied.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  // The common case (8-bit, no EXIF rotation: what cameras and the synthetic sets write) reads
  // the codes straight into one buffer and converts them by table; everything else goes
  // through ImageBuf (float decode, reorientation).
  if (auto in = OIIO::ImageInput::open(file.string(), &config)) {
    const OIIO::ImageSpec& spec = in->spec();
    const bool simple = spec.format.basetype == OIIO::TypeDesc::UINT8 &&
                        spec.get_int_attribute("Orientation", 1) == 1 && spec.width >= 1 && spec.height >= 1 &&
                        spec.nchannels >= 1 && spec.nchannels <= 4 && spec.depth <= 1;
    if (simple) {
      if (static_cast<std::size_t>(spec.width) * static_cast<std::size_t>(spec.height) > max_pixels) {
        return protocol::invalidArgument(file.string() + ": image is " + std::to_string(spec.width) + "x" +
                                         std::to_string(spec.height) + ", over the limit of " +
                                         std::to_string(max_pixels) + " pixels");
      }
      const int channels = spec.nchannels;
      PhotoImage photo;
      photo.width = spec.width;
      photo.height = spec.height;
      std::vector<std::uint8_t> codes(photo.pixelCount() * static_cast<std::size_t>(channels));
      if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, codes.data())) {
        return protocol::invalidArgument(file.string() + ": cannot decode (" + in->geterror() + ")");
      }
      const int alpha_channel =
          spec.alpha_channel >= 0 ? spec.alpha_channel : (channels == 4 ? 3 : (channels == 2 ? 1 : -1));
      photo.rgb.resize(photo.pixelCount() * 3);
      if (alpha_channel >= 0) photo.alpha.resize(photo.pixelCount());
      const bool grey = channels < 3;
      for (std::size_t i = 0; i < photo.pixelCount(); ++i) {
        const std::uint8_t* p = &codes[i * static_cast<std::size_t>(channels)];
        for (int c = 0; c < 3; ++c) photo.rgb[i * 3 + static_cast<std::size_t>(c)] = srgb8ToLinear(p[grey ? 0 : c]);
        if (alpha_channel >= 0) photo.alpha[i] = static_cast<float>(p[alpha_channel]) / 255.0f;
      }
      return photo;
    }
  }
  OIIO::ImageBuf source(file.string(), 0, 0, nullptr, &config);
  if (!source.init_spec(file.string(), 0, 0)) {
    return protocol::unsupported(file.string() + ": not a readable image (" + source.geterror() + ")");
  }
  const OIIO::ImageSpec header = source.spec();
  if (header.width < 1 || header.height < 1 || header.nchannels < 1) {
    return protocol::invalidArgument(file.string() + ": image has no pixels");
  }
  if (static_cast<std::size_t>(header.width) * static_cast<std::size_t>(header.height) > max_pixels) {
    return protocol::invalidArgument(file.string() + ": image is " + std::to_string(header.width) + "x" +
                                     std::to_string(header.height) + ", over the limit of " +
                                     std::to_string(max_pixels) + " pixels");
  }
  if (!source.read(0, 0, /*force=*/true, OIIO::TypeDesc::FLOAT)) {
    return protocol::invalidArgument(file.string() + ": cannot decode (" + source.geterror() + ")");
  }
  OIIO::ImageBuf oriented = OIIO::ImageBufAlgo::reorient(source);
  if (oriented.has_error()) {
    return protocol::internalError(file.string() + ": cannot apply orientation (" + oriented.geterror() + ")");
  }
  const OIIO::ImageSpec& spec = oriented.spec();
  const int channels = spec.nchannels;
  std::vector<float> pixels(static_cast<std::size_t>(spec.width) * spec.height * channels);
  if (!oriented.get_pixels(oriented.roi(), OIIO::TypeDesc::FLOAT, pixels.data())) {
    return protocol::internalError(file.string() + ": cannot read pixels (" + oriented.geterror() + ")");
  }
  // 8/16-bit integer formats carry sRGB-encoded values; float formats are linear already.
  const bool linear = header.format.basetype == OIIO::TypeDesc::FLOAT ||
                      header.format.basetype == OIIO::TypeDesc::HALF ||
                      header.format.basetype == OIIO::TypeDesc::DOUBLE;
  const int alpha_channel =
      spec.alpha_channel >= 0 ? spec.alpha_channel : (channels == 4 ? 3 : (channels == 2 ? 1 : -1));
  PhotoImage photo;
  photo.width = spec.width;
  photo.height = spec.height;
  photo.rgb.resize(photo.pixelCount() * 3);
  if (alpha_channel >= 0) photo.alpha.resize(photo.pixelCount());
  const bool grey = channels < 3;
  const bool eight_bit = header.format.basetype == OIIO::TypeDesc::UINT8;
  for (std::size_t i = 0; i < photo.pixelCount(); ++i) {
    const float* p = &pixels[i * static_cast<std::size_t>(channels)];
    for (int c = 0; c < 3; ++c) {
      float v = p[grey ? 0 : c];
      if (!std::isfinite(v)) v = 0;
      float& out = photo.rgb[i * 3 + static_cast<std::size_t>(c)];
      if (linear) {
        out = std::max(0.0f, v);
      } else if (eight_bit) {  // exact 8-bit codes: a table instead of pow()
        out = srgb8ToLinear(static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)));
      } else {
        out = srgbToLinear(v);
      }
    }
    if (alpha_channel >= 0) photo.alpha[i] = std::clamp(p[alpha_channel], 0.0f, 1.0f);
  }
  return photo;
}

protocol::Status writePhoto(const PhotoImage& photo, const std::filesystem::path& file) {
  const int channels = photo.hasAlpha() ? 4 : 3;
  std::vector<std::uint8_t> bytes(photo.pixelCount() * static_cast<std::size_t>(channels));
  for (std::size_t i = 0; i < photo.pixelCount(); ++i) {
    for (int c = 0; c < 3; ++c) {
      bytes[i * channels + c] = linearToSrgb8(photo.rgb[i * 3 + static_cast<std::size_t>(c)]);
    }
    if (photo.hasAlpha()) bytes[i * channels + 3] = static_cast<std::uint8_t>(std::lround(photo.alpha[i] * 255.0f));
  }
  auto out = OIIO::ImageOutput::create(file.string());
  if (!out) return protocol::unsupported(file.string() + ": no writer (" + OIIO::geterror() + ")");
  OIIO::ImageSpec spec(photo.width, photo.height, channels, OIIO::TypeDesc::UINT8);
  if (photo.hasAlpha()) {
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // our colour is not premultiplied
  }
  if (!out->open(file.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, bytes.data()) || !out->close()) {
    return protocol::ioError(file.string() + ": cannot write (" + out->geterror() + ")");
  }
  return protocol::Status::ok();
}

}  // namespace patina::bake::color
