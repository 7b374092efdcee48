#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "format_test_util.hpp"
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/curve_plot.hpp"
#include "powdem/io/vtk.hpp"

using namespace powdem::io;
using powdem::test::ScratchDir;

TEST(Vtk, WriteThenParseBack) {
  ScratchDir dir;
  std::vector<Eigen::Vector3d> x;
  std::vector<double> r, z, broken;
  for (int i = 0; i < 13; ++i) {  // 13: not a multiple of the 6 values per line
    x.emplace_back(1e-8 * i, -2e-8 * i, 1.0 / (i + 3));
    r.push_back(5e-9 + 1e-11 * i);
    z.push_back(i % 7);
    broken.push_back(i / 4);
  }
  const std::vector<IndexPair> lines{{0, 1}, {1, 2}, {5, 12}};
  write_vtp(dir.path("s.vtp"), x, r, {{"Z", z}, {"broken_bonds", broken}, {"a<b&\"c\"", z}}, lines);
  const VtpData d = read_vtp(dir.path("s.vtp"));
  EXPECT_EQ(d.number_of_points, 13u);
  EXPECT_EQ(d.number_of_lines, 3u);
  ASSERT_EQ(d.point_data.size(), 4u);
  EXPECT_EQ(d.point_data[0].first, "radius");
  ASSERT_NE(d.field("radius"), nullptr);
  EXPECT_EQ(*d.field("radius"), r);
  EXPECT_EQ(*d.field("Z"), z);
  EXPECT_EQ(*d.field("broken_bonds"), broken);
  ASSERT_NE(d.field("a<b&\"c\""), nullptr);  // names are XML-escaped and come back intact
  EXPECT_EQ(d.x, x);
  EXPECT_EQ(d.lines, lines);
  // ParaView needs the XML header and the radius as the active scalars.
  const std::string text = powdem::test::slurp(dir.path("s.vtp"));
  EXPECT_EQ(text.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\"", 0), 0u);
  EXPECT_NE(text.find("<PointData Scalars=\"radius\">"), std::string::npos);
  EXPECT_NE(text.find("NumberOfVerts=\"13\""), std::string::npos);
}

TEST(Vtk, NoBondsAndErrors) {
  ScratchDir dir;
  write_vtp(dir.path("p.vtp"), {Eigen::Vector3d(1, 2, 3)}, {0.5});
  const VtpData d = read_vtp(dir.path("p.vtp"));
  EXPECT_EQ(d.number_of_points, 1u);
  EXPECT_TRUE(d.lines.empty());
  EXPECT_THROW(write_vtp(dir.path("e.vtp"), {Eigen::Vector3d::Zero()}, {1.0}, {{"Z", {1.0, 2.0}}}), std::runtime_error);
  EXPECT_THROW(write_vtp(dir.path("e.vtp"), {Eigen::Vector3d::Zero()}, {1.0}, {{"radius", {1.0}}}), std::runtime_error);
  EXPECT_THROW(write_vtp(dir.path("e.vtp"), {Eigen::Vector3d::Zero()}, {1.0}, {}, {{0, 1}}), std::runtime_error);
  dir.write("x.vtp", "<VTKFile type=\"UnstructuredGrid\">");
  EXPECT_THROW(read_vtp(dir.path("x.vtp")), std::runtime_error);
}

TEST(CurveCsv, RoundTripAndAccess) {
  ScratchDir dir;
  CurveTable t;
  std::vector<double> e, s, b;
  for (int i = 0; i < 50; ++i) {
    e.push_back(0.001 * i);
    s.push_back(1e7 * std::sin(0.1 * i) + 1.0 / 3.0);
    b.push_back(i % 5);
  }
  t.add_column("strain", e);
  t.add_column("stress", s);
  t.add_column("breaks", b);
  write_curve_csv(dir.path("c.csv"), t);
  const std::string text = powdem::test::slurp(dir.path("c.csv"));
  EXPECT_EQ(text.rfind("strain,stress,breaks\n0,0.33333333333333331,0\n", 0), 0u);
  const CurveTable u = read_curve_csv(dir.path("c.csv"));
  EXPECT_EQ(u.names, t.names);
  EXPECT_EQ(u.rows(), 50u);
  EXPECT_EQ(u.column("stress"), s);  // exact: 17 significant digits
  EXPECT_EQ(u.column("strain"), e);
  EXPECT_TRUE(u.has("breaks"));
  EXPECT_THROW(u.column("nope"), std::out_of_range);
}

TEST(CurveCsv, ParseErrors) {
  try {
    parse_curve_csv("a,b\n1,2\n3\n", "mem.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mem.csv:3: row has 1 fields"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_curve_csv("a,b\n1,zz\n", "m"), std::runtime_error);
  EXPECT_THROW(parse_curve_csv("", "m"), std::runtime_error);
  const CurveTable t = parse_curve_csv("a, b\r\n1, 2\r\n\n", "m");  // CRLF, blanks, empty line
  EXPECT_EQ(t.names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.column("b"), std::vector<double>{2.0});
  CurveTable bad;
  bad.add_column("x", {1, 2});
  bad.add_column("y", {1});
  EXPECT_THROW(format_curve_csv(bad), std::runtime_error);
  CurveTable comma;
  comma.add_column("x,y", {1});
  EXPECT_THROW(format_curve_csv(comma), std::runtime_error);
}

TEST(CurvePlot, ScriptNamesColumnsAndPlots) {
  ScratchDir dir;
  CurveTable t;
  std::vector<double> e, s, b;
  for (int i = 0; i <= 100; ++i) {
    e.push_back(0.001 * i);
    s.push_back(5e7 * e.back() * std::exp(1 - e.back() / 0.05) / 0.05);
    b.push_back(i == 60 ? 30 : i % 3);
  }
  t.add_column("step", std::vector<double>(e.size(), 1.0));
  t.add_column("strain", e);
  t.add_column("stress", s);
  t.add_column("breaks", b);
  write_curve_csv(dir.path("c.csv"), t);
  const std::string script = curve_plot_script(dir.path("c.csv"), dir.path("c.png"), "it's a test");
  EXPECT_NE(script.find("using 2:($3*"), std::string::npos) << script;  // strain, stress are columns 2, 3
  EXPECT_NE(script.find("using 2:4 axes x1y2"), std::string::npos) << script;
  EXPECT_NE(script.find("'it''s a test'"), std::string::npos) << script;
  CurvePlotOptions no_y2;
  no_y2.y2_column = "";
  EXPECT_EQ(curve_plot_script(dir.path("c.csv"), dir.path("c.png"), "t", no_y2).find("x1y2"), std::string::npos);
  CurvePlotOptions wrong;
  wrong.y_column = "nope";
  EXPECT_THROW(curve_plot_script(dir.path("c.csv"), dir.path("c.png"), "t", wrong), std::runtime_error);

  CurvePlotOptions absent;
  absent.gnuplot = "powdem-no-such-gnuplot";
  try {
    write_curve_plot(dir.path("c.csv"), dir.path("d.png"), "t", absent);
    FAIL();
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find("not found on PATH"), std::string::npos) << err.what();
  }
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot not installed";
  write_curve_plot(dir.path("c.csv"), dir.path("c.png"), "it's a test");
  const std::string png = powdem::test::slurp(dir.path("c.png"));
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_TRUE(std::filesystem::exists(dir.path("c.png.gp")));
}
