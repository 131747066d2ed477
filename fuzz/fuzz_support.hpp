#pragma once
// What the fuzz targets share: a check that holds in release builds, and scratch files for the
// readers that take a path (an in-memory file, or a per-process folder under /dev/shm).
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

// Aborts (a libFuzzer crash) when `cond` is false; unlike assert() it survives NDEBUG.
#define FUZZ_CHECK(cond)                                                                  \
  do {                                                                                    \
    if (!(cond)) {                                                                        \
      std::fprintf(stderr, "FUZZ_CHECK failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                       \
    }                                                                                     \
  } while (0)

namespace sightline::fuzz {

// An input made of length-prefixed fields, [u16 little-endian length][bytes] each, the last one
// cut to what is left: how one input carries several files (make_corpus writes the same layout).
class Fields {
 public:
  Fields(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  // The next field; empty once the input is used up.
  std::string_view Next() {
    if (size_ < 2) {
      size_ = 0;
      return {};
    }
    size_t length = data_[0] | (size_t{data_[1]} << 8);
    data_ += 2;
    size_ -= 2;
    if (length > size_) length = size_;
    const std::string_view field(reinterpret_cast<const char*>(data_), length);
    data_ += length;
    size_ -= length;
    return field;
  }

 private:
  const uint8_t* data_;
  size_t size_;
};

// One in-memory file, rewritten per input; Path() opens it like any file.
class MemFile {
 public:
  explicit MemFile(const char* name) : fd_(memfd_create(name, MFD_CLOEXEC)) {
    FUZZ_CHECK(fd_ >= 0);
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;

  void Write(const void* data, size_t size) {
    FUZZ_CHECK(ftruncate(fd_, 0) == 0);
    size_t done = 0;
    while (done < size) {
      const ssize_t n =
          pwrite(fd_, static_cast<const char*>(data) + done, size - done, static_cast<off_t>(done));
      FUZZ_CHECK(n > 0);
      done += static_cast<size_t>(n);
    }
  }
  const std::string& Path() const { return path_; }

 private:
  int fd_;
  std::string path_;
};

// A folder of this process's own, emptied per input. On /dev/shm when there is one: the readers
// under test fsync, and tmpfs makes that free.
class ScratchDir {
 public:
  explicit ScratchDir(const char* name) {
    const std::filesystem::path base = std::filesystem::is_directory("/dev/shm")
                                           ? "/dev/shm"
                                           : std::filesystem::temp_directory_path();
    path_ = (base / (std::string("sightline-") + name + "-" + std::to_string(getpid()))).string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  // Removes everything inside.
  void Clear() const {
    for (const auto& entry : std::filesystem::directory_iterator(path_))
      std::filesystem::remove_all(entry.path());
  }
  std::string File(const std::string& relative) const { return path_ + "/" + relative; }
  void Write(const std::string& relative, std::string_view bytes) const {
    const std::filesystem::path p = File(relative);
    std::filesystem::create_directories(p.parent_path());
    std::ofstream out(p, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    FUZZ_CHECK(out.good());
  }
  const std::string& Path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace sightline::fuzz
