#include <gtest/gtest.h>

#include <cmath>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "support/test_support.h"

namespace seamap {
namespace {

using testing::At;
using testing::ExpectErrorAt;
using testing::WriteText;

TEST(Csv, ReadsColumnsByNameWithPreamble) {
  const fs::path dir = testing::FreshDir("Csv.Reads");
  const fs::path p = WriteText(dir, "a.csv", "# seamap demo v1\n\nb, a ,c\n1, 2.5,x\n\n3,-4e-3,\n");
  CsvReader csv(p.string());
  ASSERT_EQ(csv.preamble().size(), 1u);
  EXPECT_NO_THROW(CheckCsvMagic(csv, "demo", 1));
  EXPECT_THROW(CheckCsvMagic(csv, "demo", 2), FormatError);
  EXPECT_THROW(CheckCsvMagic(csv, "other", 1), FormatError);
  const int a = csv.RequireColumn("a"), c = csv.RequireColumn("c");
  EXPECT_EQ(csv.Column("zzz"), -1);
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.line(), 4);
  EXPECT_DOUBLE_EQ(csv.Double(a), 2.5);
  EXPECT_EQ(csv.String(c), "x");
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.line(), 6);
  EXPECT_DOUBLE_EQ(csv.Double(a), -4e-3);
  EXPECT_FALSE(csv.OptionalDouble(c).has_value());
  EXPECT_FALSE(csv.Next());
}

TEST(Csv, ErrorsNameFileLineAndColumn) {
  const fs::path dir = testing::FreshDir("Csv.Errors");
  const fs::path p = WriteText(dir, "b.csv", "t,v\n1,2\n2,abc\n3,nan\n4\n");
  CsvReader csv(p.string());
  const int v = csv.RequireColumn("v");
  ExpectErrorAt([&] { csv.RequireColumn("missing"); }, At(p, 1), "missing required column 'missing'");
  ASSERT_TRUE(csv.Next());
  ASSERT_TRUE(csv.Next());
  ExpectErrorAt([&] { csv.Double(v); }, At(p, 3), "column 'v': expected a number, found 'abc'");
  ASSERT_TRUE(csv.Next());
  ExpectErrorAt([&] { csv.Double(v); }, At(p, 4), "expected a finite number");
  ExpectErrorAt([&] { csv.Next(); }, At(p, 5), "expected 2 fields");
  const fs::path empty = WriteText(dir, "empty.csv", "\n\n");
  EXPECT_THROW(CsvReader(empty.string()), InputError);
  EXPECT_THROW(CsvReader((dir / "absent.csv").string()), IoError);
  const fs::path dup = WriteText(dir, "dup.csv", "a,a\n");
  ExpectErrorAt([&] { CsvReader r(dup.string()); }, At(dup, 1), "duplicate column 'a'");
}

TEST(Csv, NumberFormatting) {
  EXPECT_EQ(FormatNumber(std::nan("")), "");
  EXPECT_EQ(FormatFixed(std::nan(""), 3), "");
  EXPECT_EQ(FormatFixed(1.23456, 2), "1.23");
  EXPECT_DOUBLE_EQ(std::stod(FormatNumber(0.1 + 0.2)), 0.1 + 0.2);
}

}  // namespace
}  // namespace seamap
