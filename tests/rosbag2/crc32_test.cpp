// The MCAP reader's CRC-32 (folded with carry-less multiplication where the CPU has it) against
// zlib's, on messages of every length around the folding's block sizes and at random, and on
// continued computations.
#include "storage.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <random>
#include <vector>

namespace tether {
namespace {

TEST(McapCrc32, IsZlibsOnEveryLength) {
  std::mt19937 rng(42);
  std::vector<std::uint8_t> bytes(70000);
  for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(rng());
  for (std::size_t n = 0; n <= 300; ++n)  // every tail after 64- and 16-byte blocks
    ASSERT_EQ(ros2::crc32(0, bytes.data(), n), crc32_z(0, bytes.data(), n)) << n;
  for (int k = 0; k < 500; ++k) {
    const std::size_t at = rng() % 1000, n = rng() % 60000;
    const std::uint32_t start = k % 2 ? static_cast<std::uint32_t>(rng()) : 0;
    ASSERT_EQ(ros2::crc32(start, bytes.data() + at, n), crc32_z(start, bytes.data() + at, n)) << n;
  }
  // Continued: the CRC of a message in two pieces is that of the whole.
  const std::uint32_t head = ros2::crc32(0, bytes.data(), 12345);
  EXPECT_EQ(ros2::crc32(head, bytes.data() + 12345, 40000), crc32_z(0, bytes.data(), 52345));
  EXPECT_EQ(ros2::crc32(0, reinterpret_cast<const std::uint8_t*>("123456789"), 9), 0xCBF43926u);  // the check value
}

}  // namespace
}  // namespace tether
