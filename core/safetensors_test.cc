#include "core/safetensors.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

std::string WithHeader(const std::string& json, const std::string& data) {
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((json.size() >> (8 * i)) & 0xff);
  return out + json + data;
}

std::string ReasonOf(const std::string& bytes) {
  try {
    ParseSafetensors(bytes, "w.safetensors");
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "w.safetensors");
    return e.reason();
  }
  return "no error";
}

TEST(SafetensorsTest, RoundTripsTensorsAndMetadata) {
  std::map<std::string, at::Tensor> tensors = {
      {"a.weight", at::rand({3, 4})},
      {"b.bias", at::arange(5, at::kLong)},
      {"c.half", at::rand({2}).to(at::kHalf)},
      {"empty", at::empty({0, 3})},
  };
  SafetensorsFile file =
      ParseSafetensors(SerializeSafetensors(tensors, {{"format", "pt"}}), "mem");
  ASSERT_EQ(file.tensors.size(), 4u);
  for (const auto& [name, t] : tensors) EXPECT_TRUE(at::equal(file.Get(name), t)) << name;
  EXPECT_EQ(file.metadata.at("format"), "pt");
  EXPECT_EQ(file.sha256.size(), 64u);
  EXPECT_THROW(file.Get("missing"), FileError);
  EXPECT_THROW(file.Get("a.weight", {4, 3}), FileError);
}

TEST(SafetensorsTest, ReadsTheReferenceTestVector) {
  // From the safetensors crate: {"test":{"dtype":"I32","shape":[2,2],"data_offsets":[0,16]}}.
  const std::string json = R"({"test":{"dtype":"I32","shape":[2,2],"data_offsets":[0,16]}})";
  std::string data(16, '\0');
  SafetensorsFile file = ParseSafetensors(WithHeader(json, data), "vec");
  EXPECT_EQ(file.Get("test").sizes(), (at::IntArrayRef{2, 2}));
  EXPECT_EQ(file.Get("test").scalar_type(), at::kInt);
}

TEST(SafetensorsTest, MalformedFilesAreClearErrors) {
  EXPECT_NE(ReasonOf("").find("too short"), std::string::npos);
  EXPECT_NE(ReasonOf(std::string("\xff\xff\xff\xff\xff\xff\xff\x7f", 8)).find("absurd"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader("{", "")).find("not valid JSON"), std::string::npos);
  std::string truncated = WithHeader(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", "");
  EXPECT_NE(ReasonOf(truncated.substr(0, 20)).find("truncated"), std::string::npos);
  EXPECT_NE(ReasonOf(truncated).find("out of bounds"), std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})",
                                std::string(4, '\0')))
                .find("need"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"Q7","shape":[1],"data_offsets":[0,1]}})",
                                std::string(1, '\0')))
                .find("unsupported dtype"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"U8","shape":[1],"data_offsets":[1,2]}})",
                                std::string(2, '\0')))
                .find("not contiguous"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"U8","shape":[1],"data_offsets":[0,1]}})",
                                std::string(3, '\0')))
                .find("trailing"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"U8","shape":[-1],"data_offsets":[0,1]}})",
                                std::string(1, '\0')))
                .find("non-negative"),
            std::string::npos);
  EXPECT_NE(ReasonOf(WithHeader(R"({"a":{"dtype":"U8","shape":[1]}})", "")).find("data_offsets"),
            std::string::npos);
  EXPECT_THROW(ReadSafetensors("/nonexistent.safetensors"), FileError);
}

// Regression: a header number beyond double range was an nlohmann out_of_range, not a FileError.
TEST(SafetensorsTest, HeaderNumbersOutOfRangeAreFileErrors) {
  std::string header = "{\"w\": {\"dtype\": \"F32\", \"shape\": [1e999], \"data_offsets\": [0, 4]}}";
  std::string bytes(8, '\0');
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  bytes += header + std::string(4, '\0');
  try {
    (void)ParseSafetensors(bytes, "big.safetensors");
    FAIL() << "accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "big.safetensors");
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wsnerf
