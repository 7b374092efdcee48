#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "format_test_util.hpp"
#include "powdem/io/sample_file.hpp"
#include "powdem/io/xyzr.hpp"

using namespace powdem::io;
using powdem::test::ScratchDir;

namespace {
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Awkward doubles on purpose: full mantissas, tiny and huge exponents, negative zero.
std::vector<double> awkward(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(g() >> 11) * 0x1.0p-53;
    v.push_back((u - 0.5) * std::pow(10.0, static_cast<int>(g() % 40) - 30));
  }
  v[0] = -0.0;
  v[1] = 5e-324;  // smallest subnormal
  v[2] = 1.0 / 3.0;
  return v;
}
}  // namespace

TEST(Xyzr, RoundTripIsExact) {
  ScratchDir dir;
  const auto c = awkward(300, 1);
  std::vector<Eigen::Vector3d> x;
  std::vector<double> r;
  for (std::size_t i = 0; i < 100; ++i) {
    x.emplace_back(c[3 * i], c[3 * i + 1], c[3 * i + 2]);
    r.push_back(5e-9 * (1.0 + 0.05 * std::abs(c[3 * i + 1]) / (1.0 + std::abs(c[3 * i + 1]))));
  }
  write_xyzr(dir.path("s.xyzr"), x, r, "sample 7\nseed=3");
  const XyzrData d = read_xyzr(dir.path("s.xyzr"));
  ASSERT_EQ(d.x.size(), 100u);
  for (std::size_t i = 0; i < 100; ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(d.x[i][k], x[i][k])) << i;
    EXPECT_TRUE(same_bits(d.r[i], r[i]));
  }
  EXPECT_NE(powdem::test::slurp(dir.path("s.xyzr")).find("# seed=3\n"), std::string::npos);
}

TEST(Xyzr, ReadsCommentsAndBlankLines) {
  ScratchDir dir;
  dir.write("a.xyzr", "# header\n\n  1e-9 2e-9\t3e-9 5e-9\n   # indented comment\n+0.5 -1 0 1\r\n");
  const XyzrData d = read_xyzr(dir.path("a.xyzr"));
  ASSERT_EQ(d.r.size(), 2u);
  EXPECT_EQ(d.x[0], Eigen::Vector3d(1e-9, 2e-9, 3e-9));
  EXPECT_EQ(d.x[1], Eigen::Vector3d(0.5, -1, 0));
  EXPECT_EQ(d.r[1], 1.0);
}

TEST(Xyzr, ErrorsNameFileAndLine) {
  ScratchDir dir;
  dir.write("bad.xyzr", "# ok\n1 2 3 4\n1 2 x 4\n");
  try {
    read_xyzr(dir.path("bad.xyzr"));
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.xyzr:3:"), std::string::npos) << m;
    EXPECT_NE(m.find("'x'"), std::string::npos) << m;
  }
  dir.write("short.xyzr", "1 2 3\n");
  EXPECT_THROW(read_xyzr(dir.path("short.xyzr")), std::runtime_error);
  dir.write("neg.xyzr", "1 2 3 -1\n");
  EXPECT_THROW(read_xyzr(dir.path("neg.xyzr")), std::runtime_error);
  EXPECT_THROW(read_xyzr(dir.path("missing.xyzr")), std::runtime_error);
  EXPECT_THROW(write_xyzr(dir.path("w.xyzr"), {Eigen::Vector3d::Zero()}, {}), std::runtime_error);
}

TEST(SampleFile, RoundTripIsBitExact) {
  ScratchDir dir;
  SampleFile s;
  const auto c = awkward(600, 2);
  for (std::size_t i = 0; i < 150; ++i) {
    s.id.push_back(1000 + 7 * i);
    s.x.emplace_back(c[3 * i], c[3 * i + 1], c[3 * i + 2]);
    s.r.push_back(std::abs(c[450 + i]) + 1e-9);
  }
  for (std::size_t i = 1; i < 150; i += 2) s.bonds.push_back({s.id[i - 1], s.id[i], c[i] * 1e-9, std::abs(c[i + 1])});
  s.meta = {{"bond_state", "aggregate"}, {"seed", "42"}, {"note", "a = b, with spaces"}};
  save_sample(dir.path("s.sample"), s);
  const SampleFile t = load_sample(dir.path("s.sample"));
  EXPECT_EQ(t.id, s.id);
  ASSERT_EQ(t.x.size(), s.x.size());
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(t.x[i][k], s.x[i][k]));
    EXPECT_TRUE(same_bits(t.r[i], s.r[i]));
  }
  ASSERT_EQ(t.bonds.size(), s.bonds.size());
  for (std::size_t i = 0; i < s.bonds.size(); ++i) {
    EXPECT_EQ(t.bonds[i].i, s.bonds[i].i);
    EXPECT_TRUE(same_bits(t.bonds[i].a_b, s.bonds[i].a_b));
    EXPECT_TRUE(same_bits(t.bonds[i].d0, s.bonds[i].d0));
  }
  EXPECT_EQ(t.meta, s.meta);
  EXPECT_EQ(t.meta_value("note").value_or(""), "a = b, with spaces");
  EXPECT_FALSE(t.meta_value("absent"));
  // Saving what was loaded gives the same bytes.
  save_sample(dir.path("t.sample"), t);
  EXPECT_EQ(powdem::test::slurp(dir.path("s.sample")), powdem::test::slurp(dir.path("t.sample")));
}

TEST(SampleFile, HeaderIsSelfDescribing) {
  ScratchDir dir;
  SampleFile s;
  s.id = {0, 1};
  s.x = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1e-8, 0, 0)};
  s.r = {5e-9, 5e-9};
  s.bonds = {{0, 1, 3e-9, 9.9e-9}};
  save_sample(dir.path("h.sample"), s);
  const std::string text = powdem::test::slurp(dir.path("h.sample"));
  for (const char* line : {"format=powdem-sample\n", "version=1\n", "units=SI (m)\n", "particles=2\n", "bonds=1\n",
                           "columns=id x y z r\n", "bond_columns=i j a_b d0\n", "particles:\n0 0 0 0 5.0000000000000001e-09\n",
                           "bonds:\n0 1 3e-09 9.8999999999999993e-09\nend\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
}

TEST(SampleFile, RejectsBadFiles) {
  ScratchDir dir;
  const std::string head = "format=powdem-sample\nversion=1\nunits=SI (m)\nparticles=2\nbonds=1\n";
  auto expect_error = [&](const std::string& name, const std::string& text, const std::string& needle) {
    dir.write(name, text);
    try {
      load_sample(dir.path(name));
      ADD_FAILURE() << name << ": no throw";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("v2.sample", "format=powdem-sample\nversion=2\n", "v2.sample:2: unsupported version 2");
  expect_error("fmt.sample", "format=other\n", "fmt.sample:1:");
  expect_error("count.sample", head + "particles:\n0 0 0 0 1\nbonds:\n", "count.sample:8: particle table has 1 rows");
  expect_error("trunc.sample", head + "particles:\n0 0 0 0 1\n1 1 0 0 1\nbonds:\n0 1 0.1 2\n", "truncated");
  expect_error("id.sample", head + "particles:\n0 0 0 0 1\n1 1 0 0 1\nbonds:\n0 5 0.1 2\nend\n", "unknown particle id");
  expect_error("row.sample", head + "particles:\n0 0 0 1\n", "row.sample:7: particle row needs 5 fields");
  SampleFile s;
  s.id = {0};
  s.x = {Eigen::Vector3d::Zero()};
  s.r = {1.0};
  s.meta = {{"particles", "3"}};
  EXPECT_THROW(save_sample(dir.path("m.sample"), s), std::runtime_error);
  s.meta = {{"ok", "two\nlines"}};
  EXPECT_THROW(save_sample(dir.path("m.sample"), s), std::runtime_error);
}
