// PNG encoding and base64 for report.html: the file decodes (zlib, filters undone) to exactly
// the pixels, its chunks carry correct CRCs, and base64 matches RFC 4648's test vectors.
#include <gtest/gtest.h>
#include <zlib.h>

#include "sprayplan/image.h"

namespace sprayplan {
namespace {

std::uint32_t be32(const std::string& s, size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) | (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint8_t(s[at + 3]);
}

TEST(Image, PngDecodesToThePixels) {
  Image im(7, 5, {10, 20, 30});
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x)
      im.set(x, y, {std::uint8_t(37 * x + 11 * y), std::uint8_t(255 - 13 * x), std::uint8_t(y * 50)});
  const std::string png = encode_png(im);
  ASSERT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // Walk the chunks, checking each CRC, collecting IDAT.
  size_t at = 8;
  std::string idat;
  std::vector<std::string> types;
  while (at < png.size()) {
    const std::uint32_t len = be32(png, at);
    const std::string type = png.substr(at + 4, 4);
    types.push_back(type);
    const std::string body = png.substr(at + 4, 4 + len);
    EXPECT_EQ(be32(png, at + 8 + len), crc32(0, reinterpret_cast<const Bytef*>(body.data()), uInt(body.size())))
        << type;
    if (type == "IHDR") {
      EXPECT_EQ(be32(png, at + 8), 7u);
      EXPECT_EQ(be32(png, at + 12), 5u);
      EXPECT_EQ(png[at + 16], 8);  // bit depth
      EXPECT_EQ(png[at + 17], 2);  // RGB
    }
    if (type == "IDAT") idat += png.substr(at + 8, len);
    at += 12 + len;
  }
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  uLongf size = 5 * (1 + 7 * 3);
  std::string raw(size, '\0');
  ASSERT_EQ(uncompress(reinterpret_cast<Bytef*>(raw.data()), &size, reinterpret_cast<const Bytef*>(idat.data()),
                       uLong(idat.size())),
            Z_OK);
  ASSERT_EQ(size, 5u * 22u);
  for (int y = 0; y < 5; ++y) {
    const std::uint8_t filter = std::uint8_t(raw[y * 22]);
    ASSERT_LE(filter, 1);
    std::vector<std::uint8_t> line(21);
    for (int k = 0; k < 21; ++k) {
      const std::uint8_t v = std::uint8_t(raw[y * 22 + 1 + k]);
      line[k] = filter == 1 && k >= 3 ? std::uint8_t(v + line[k - 3]) : v;
    }
    for (int x = 0; x < 7; ++x) {
      const Rgb c = im.at(x, y);
      EXPECT_EQ(line[3 * x], c[0]);
      EXPECT_EQ(line[3 * x + 1], c[1]);
      EXPECT_EQ(line[3 * x + 2], c[2]);
    }
  }
}

TEST(Image, Base64MatchesRfc4648) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foob"), "Zm9vYg==");
  EXPECT_EQ(base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64(std::string("\xff\xfe\x00", 3)), "//4A");
}

}  // namespace
}  // namespace sprayplan
