// PNG writing without libpng or zlib: an LZ77 + fixed-Huffman deflate (RFC 1951) in a zlib
// wrapper (RFC 1950), CRC-32 chunks (PNG spec). Plots are mostly flat colour, so fixed codes
// with long matches compress them well; no dynamic Huffman tables are needed.
#include "figure.hpp"

#include <algorithm>
#include <array>
#include <cstring>

namespace tether::figure {
namespace {

class BitWriter {
 public:
  explicit BitWriter(std::vector<std::uint8_t>& out) : out_(out) {}

  // Appends the `count` low bits of `bits`, least significant first (deflate's bit order).
  void put(std::uint32_t bits, int count) {
    buffer_ |= static_cast<std::uint64_t>(bits) << filled_;
    filled_ += count;
    while (filled_ >= 8) {
      out_.push_back(static_cast<std::uint8_t>(buffer_ & 0xFFu));
      buffer_ >>= 8;
      filled_ -= 8;
    }
  }

  // Huffman codes are defined most significant bit first.
  void put_code(std::uint32_t code, int length) {
    std::uint32_t reversed = 0;
    for (int i = 0; i < length; ++i) reversed |= ((code >> i) & 1u) << (length - 1 - i);
    put(reversed, length);
  }

  void flush() {
    if (filled_ > 0) out_.push_back(static_cast<std::uint8_t>(buffer_ & 0xFFu));
    buffer_ = 0;
    filled_ = 0;
  }

 private:
  std::vector<std::uint8_t>& out_;
  std::uint64_t buffer_ = 0;
  int filled_ = 0;
};

// RFC 1951, section 3.2.6: the fixed literal/length code.
void put_literal_or_length_symbol(BitWriter& bits, int symbol) {
  if (symbol < 144) bits.put_code(0x30u + static_cast<std::uint32_t>(symbol), 8);
  else if (symbol < 256) bits.put_code(0x190u + static_cast<std::uint32_t>(symbol - 144), 9);
  else if (symbol < 280) bits.put_code(static_cast<std::uint32_t>(symbol - 256), 7);
  else bits.put_code(0xC0u + static_cast<std::uint32_t>(symbol - 280), 8);
}

constexpr std::array<int, 29> kLengthBase = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                             31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr std::array<int, 29> kLengthExtra = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                              2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr std::array<int, 30> kDistanceBase = {1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
                                               193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr std::array<int, 30> kDistanceExtra = {0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6,
                                                6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

void put_match(BitWriter& bits, int length, int distance) {
  int l = 28;
  while (kLengthBase[static_cast<std::size_t>(l)] > length) --l;
  put_literal_or_length_symbol(bits, 257 + l);
  if (kLengthExtra[static_cast<std::size_t>(l)] > 0) {
    bits.put(static_cast<std::uint32_t>(length - kLengthBase[static_cast<std::size_t>(l)]), kLengthExtra[static_cast<std::size_t>(l)]);
  }
  int d = 29;
  while (kDistanceBase[static_cast<std::size_t>(d)] > distance) --d;
  bits.put_code(static_cast<std::uint32_t>(d), 5);
  if (kDistanceExtra[static_cast<std::size_t>(d)] > 0) {
    bits.put(static_cast<std::uint32_t>(distance - kDistanceBase[static_cast<std::size_t>(d)]), kDistanceExtra[static_cast<std::size_t>(d)]);
  }
}

std::uint32_t adler32(const std::vector<std::uint8_t>& data) {
  std::uint32_t a = 1, b = 0;
  std::size_t i = 0;
  while (i < data.size()) {
    // 5552 bytes keep the sums below 2^32 between reductions (RFC 1950).
    const std::size_t end = std::min(data.size(), i + 5552);
    for (; i < end; ++i) {
      a += data[i];
      b += a;
    }
    a %= 65521u;
    b %= 65521u;
  }
  return (b << 16) | a;
}

const std::array<std::uint32_t, 256>& crc_table() {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  return table;
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0) {
  const auto& table = crc_table();
  crc ^= 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

void put_u32_be(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

void put_chunk(std::vector<std::uint8_t>& png, const char type[4], const std::vector<std::uint8_t>& data) {
  put_u32_be(png, static_cast<std::uint32_t>(data.size()));
  const std::size_t type_at = png.size();
  png.insert(png.end(), type, type + 4);
  png.insert(png.end(), data.begin(), data.end());
  put_u32_be(png, crc32(png.data() + type_at, data.size() + 4));
}

}  // namespace

std::vector<std::uint8_t> zlib_compress(const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> out;
  out.reserve(data.size() / 8 + 64);
  out.push_back(0x78);  // deflate, 32 KiB window
  out.push_back(0x01);  // no dictionary, fastest level; (0x78 << 8 | 0x01) % 31 == 0
  BitWriter bits(out);
  bits.put(1, 1);  // BFINAL: one block
  bits.put(1, 2);  // BTYPE 01: fixed Huffman codes

  constexpr int kWindow = 32768;
  constexpr int kHashBits = 15;
  constexpr int kMaxChain = 48;
  constexpr int kMinMatch = 3;
  constexpr int kMaxMatch = 258;
  std::vector<int> head(1u << kHashBits, -1);
  std::vector<int> previous(kWindow, -1);
  const int n = static_cast<int>(data.size());
  auto hash_at = [&](int i) {
    const std::uint32_t v = (static_cast<std::uint32_t>(data[static_cast<std::size_t>(i)]) << 16) |
                            (static_cast<std::uint32_t>(data[static_cast<std::size_t>(i + 1)]) << 8) |
                            data[static_cast<std::size_t>(i + 2)];
    return static_cast<int>((v * 2654435761u) >> (32 - kHashBits));
  };
  auto insert = [&](int i) {
    if (i + kMinMatch > n) return;
    const int h = hash_at(i);
    previous[static_cast<std::size_t>(i % kWindow)] = head[static_cast<std::size_t>(h)];
    head[static_cast<std::size_t>(h)] = i;
  };

  int i = 0;
  while (i < n) {
    int best_length = 0, best_distance = 0;
    if (i + kMinMatch <= n) {
      const int max_length = std::min(kMaxMatch, n - i);
      int candidate = head[static_cast<std::size_t>(hash_at(i))];
      for (int chain = 0; candidate >= 0 && i - candidate <= kWindow && chain < kMaxChain; ++chain) {
        int length = 0;
        while (length < max_length && data[static_cast<std::size_t>(candidate + length)] == data[static_cast<std::size_t>(i + length)]) {
          ++length;
        }
        if (length > best_length) {
          best_length = length;
          best_distance = i - candidate;
          if (length == max_length) break;
        }
        const int next = previous[static_cast<std::size_t>(candidate % kWindow)];
        if (next >= candidate) break;  // the slot was reused by a newer position
        candidate = next;
      }
    }
    if (best_length >= kMinMatch) {
      put_match(bits, best_length, best_distance);
      for (int k = 0; k < best_length; ++k) insert(i + k);
      i += best_length;
    } else {
      put_literal_or_length_symbol(bits, data[static_cast<std::size_t>(i)]);
      insert(i);
      ++i;
    }
  }
  put_literal_or_length_symbol(bits, 256);  // end of block
  bits.flush();
  put_u32_be(out, adler32(data));
  return out;
}

std::vector<std::uint8_t> encode_png(int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  const std::size_t row_bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  std::vector<std::uint8_t> raw;
  raw.reserve((row_bytes + 1) * static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);  // filter: none (flat colours already give long matches)
    const std::uint8_t* row = pixels.data() + static_cast<std::size_t>(y) * row_bytes;
    raw.insert(raw.end(), row, row + row_bytes);
  }

  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> header;
  put_u32_be(header, static_cast<std::uint32_t>(width));
  put_u32_be(header, static_cast<std::uint32_t>(height));
  header.push_back(8);                              // bit depth
  header.push_back(channels == 4 ? 6 : 2);          // colour type: RGBA or RGB
  header.push_back(0);                              // compression: deflate
  header.push_back(0);                              // filter method 0
  header.push_back(0);                              // no interlace
  put_chunk(png, "IHDR", header);
  put_chunk(png, "IDAT", zlib_compress(raw));
  put_chunk(png, "IEND", {});
  return png;
}

std::string base64(const std::vector<std::uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t b0 = bytes[i];
    const std::uint32_t b1 = i + 1 < bytes.size() ? bytes[i + 1] : 0;
    const std::uint32_t b2 = i + 2 < bytes.size() ? bytes[i + 2] : 0;
    const std::uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < bytes.size() ? kAlphabet[v & 63] : '=');
  }
  return out;
}

}  // namespace tether::figure
