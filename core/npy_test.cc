#include "core/npy.h"

#include <gtest/gtest.h>

#include <cstring>

#include "core/error.h"

namespace wsnerf {
namespace {

std::string Header(const std::string& dict, int version = 1) {
  std::string h = dict;
  const size_t prefix = version == 1 ? 10 : 12;
  h.append((64 - (prefix + h.size() + 1) % 64) % 64, ' ');
  h.push_back('\n');
  std::string out = "\x93NUMPY";
  out.push_back(static_cast<char>(version));
  out.push_back('\0');
  const size_t n = h.size();
  out.push_back(static_cast<char>(n & 0xff));
  out.push_back(static_cast<char>((n >> 8) & 0xff));
  if (version != 1) {
    out.push_back('\0');
    out.push_back('\0');
  }
  return out + h;
}

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

TEST(NpyTest, RoundTripsAllDtypes) {
  for (at::ScalarType type : {at::kDouble, at::kFloat, at::kLong, at::kInt, at::kByte}) {
    at::Tensor t = (at::rand({3, 4, 2}) * 100).to(type);
    at::Tensor back = ParseNpy(SerializeNpy(t), "mem");
    EXPECT_EQ(back.scalar_type(), type);
    EXPECT_TRUE(at::equal(back, t));
  }
  at::Tensor vec = at::arange(5, at::kDouble);
  EXPECT_TRUE(at::equal(ParseNpy(SerializeNpy(vec), "mem"), vec));
  at::Tensor scalar = at::tensor(3.5, at::kDouble).reshape({});
  EXPECT_EQ(ParseNpy(SerializeNpy(scalar), "mem").item<double>(), 3.5);
}

TEST(NpyTest, ReadsFortranOrderAndVersion2) {
  // numpy.asfortranarray(np.arange(6.).reshape(2,3)) stores columns: 0 3 1 4 2 5.
  std::string f = Header("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }") +
                  Bytes(std::vector<double>{0, 3, 1, 4, 2, 5});
  at::Tensor t = ParseNpy(f, "f.npy");
  EXPECT_TRUE(at::equal(t, at::arange(6, at::kDouble).reshape({2, 3})));
  std::string v2 = Header("{'descr': '<i8', 'fortran_order': False, 'shape': (2,), }", 2) +
                   Bytes(std::vector<int64_t>{7, -9});
  at::Tensor t2 = ParseNpy(v2, "v2.npy");
  EXPECT_EQ(t2[1].item<int64_t>(), -9);
}

TEST(NpyTest, MalformedInputIsAClearError) {
  const std::string good = Header("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }") +
                           Bytes(std::vector<float>{1, 2});
  auto error_of = [](const std::string& bytes) -> std::string {
    try {
      ParseNpy(bytes, "x.npy");
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), "x.npy");
      return e.reason();
    }
    return "no error";
  };
  EXPECT_NE(error_of("").find("too short"), std::string::npos);
  EXPECT_NE(error_of("NOTNUMPY00000000").find("wrong magic"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.size() - 3)).find("bytes"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, 20)).find("truncated"), std::string::npos);
  std::string absurd = good;
  absurd[6] = 2;  // v2: 4-byte header length read from the dict bytes -> absurd
  absurd.insert(10, "\xff\xff");
  EXPECT_NE(error_of(absurd).find("header"), std::string::npos);
  EXPECT_NE(error_of(Header("{'descr': '>f8', 'fortran_order': False, 'shape': (1,), }") +
                     std::string(8, '\0'))
                .find("unsupported .npy dtype"),
            std::string::npos);
  EXPECT_NE(error_of(Header("{'descr': '<f8', 'shape': (1,), }") + std::string(8, '\0'))
                .find("fortran_order"),
            std::string::npos);
  EXPECT_NE(error_of(Header("{'descr': '<f8', 'fortran_order': False, 'shape': (a,), }"))
                .find("non-integer"),
            std::string::npos);
  std::string bad_version = good;
  bad_version[6] = 9;
  EXPECT_NE(error_of(bad_version).find("version"), std::string::npos);
  EXPECT_THROW(ReadNpy("/nonexistent/poses_bounds.npy"), FileError);
}

}  // namespace
}  // namespace wsnerf
