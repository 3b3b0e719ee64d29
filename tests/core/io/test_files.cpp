// Input files and atomic result files (core/io/files.h): every reader's open errors, the
// size limit, and writes that never leave a half-written file under the target's name.
#include <somato/core/io/files.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/bvh.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/trc.h>
#include <test_support.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace somato {
namespace files_test {

namespace fs = std::filesystem;

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(InputFiles, ReadsEveryByte) {
  const std::string dir = test::tempDir("read");
  const std::string bytes = std::string("a\0b\r\n\xff", 6);
  writeBytes(dir + "/x.bin", bytes);
  EXPECT_EQ(readInputFile(dir + "/x.bin", "test file"), bytes);
  EXPECT_EQ(checkInputFile(dir + "/x.bin", "test file"), 6u);
  writeBytes(dir + "/empty", "");
  EXPECT_EQ(readInputFile(dir + "/empty", "test file"), "");
}

TEST(InputFiles, SayWhyAFileCannotBeRead) {
  const std::string dir = test::tempDir("why");
  test::expectInputError([&] { readInputFile(dir + "/missing.c3d", "C3D file"); },
                         {dir + "/missing.c3d", "cannot read the C3D file: the file does not exist"});
  test::expectInputError([&] { readInputFile(dir, "C3D file"); },
                         {dir, "is a directory, not a C3D file"});
  test::expectInputError([&] { readInputFile("", "model file"); }, {"no model file given"});
  writeBytes(dir + "/big.trc", std::string(1000, 'x'));
  test::expectInputError([&] { readInputFile(dir + "/big.trc", "TRC marker file", 999); },
                         {"the TRC marker file is 1000 bytes, larger than the 999 bytes"});
  EXPECT_EQ(readInputFile(dir + "/big.trc", "TRC marker file", 1000).size(), 1000u);
  EXPECT_GE(defaultMaxInputBytes(), std::uint64_t(64) << 20);
}

TEST(InputFiles, EveryReaderNamesTheFileAndTheReason) {
  const std::string dir = test::tempDir("readers");
  const std::string missing = dir + "/nothing";
  test::expectInputError([&] { readC3d(dir); }, {"is a directory, not a C3D file"});
  test::expectInputError([&] { readC3d(missing); }, {missing, "does not exist"});
  test::expectInputError([&] { readTrc(dir); }, {"is a directory, not a TRC marker file"});
  test::expectInputError([&] { readBvh(missing); }, {missing, "does not exist"});
  test::expectInputError([&] { readSto(dir); }, {"is a directory, not a storage file"});
  test::expectInputError([&] { loadModel(missing); }, {missing, "cannot read the model file"});
}

TEST(AtomicWrite, ReplacesTheFileWholeAndLeavesNoTemporary) {
  const std::string dir = test::tempDir("atomic");
  const std::string path = dir + "/tau.sto";
  writeFileAtomically(path, "first");
  EXPECT_EQ(test::readFile(path), "first");
  writeFileAtomically(path, std::string(100000, 'z'));
  EXPECT_EQ(test::readFile(path), std::string(100000, 'z'));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "tau.sto");
  }
  EXPECT_EQ(entries, 1);
}

TEST(AtomicWrite, AFailedWriteLeavesTheTargetAsItWas) {
  const std::string dir = test::tempDir("fail");
  // The folder does not exist: an error naming the file, nothing created.
  try {
    writeFileAtomically(dir + "/no/such/folder/x.sto", "data");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write '" + dir + "/no/such/folder/x.sto'"),
              std::string::npos)
        << e.what();
  }
  // The target is a directory: refused, the directory and its content untouched, no
  // temporary left.
  fs::create_directory(dir + "/out.sto");
  writeBytes(dir + "/out.sto/inside", "keep");
  EXPECT_THROW(writeFileAtomically(dir + "/out.sto", "data"), std::runtime_error);
  EXPECT_EQ(test::readFile(dir + "/out.sto/inside"), "keep");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path().filename() != "out.sto";
  EXPECT_EQ(entries, 0);
}

}  // namespace files_test
}  // namespace somato
