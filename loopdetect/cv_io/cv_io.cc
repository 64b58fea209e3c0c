#include "loopdetect/cv_io/cv_io.h"

#include <dlfcn.h>
#include <limits.h>
#include <stdlib.h>

#include <cstdlib>
#include <mutex>
#include <vector>

#include "loopdetect/errors.h"

#ifndef LOOPDETECT_CV_IO_INSTALL_PATH
#define LOOPDETECT_CV_IO_INSTALL_PATH ""
#endif
#ifndef LOOPDETECT_CV_IO_LIBDIR
#define LOOPDETECT_CV_IO_LIBDIR "lib"
#endif

namespace loopdetect::internal {
namespace {

constexpr const char* kModuleName = "loopdetect_cv_io.so";
const char kAnchor = 0;  // an address inside the object that holds this code

std::string Directory(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

std::string RealPath(const std::string& path) {
  char resolved[PATH_MAX];
  return ::realpath(path.c_str(), resolved) ? std::string(resolved) : std::string();
}

std::vector<std::string> Candidates() {
  std::vector<std::string> out;
  if (const char* env = std::getenv("LOOPDETECT_CV_IO_MODULE"); env && *env) out.push_back(env);
  // Next to the executable, and where the install puts the module relative to it.
  const std::string exe = RealPath("/proc/self/exe");
  if (!exe.empty()) {
    out.push_back(Directory(exe) + "/" + kModuleName);
    out.push_back(Directory(exe) + "/../" LOOPDETECT_CV_IO_LIBDIR "/loopdetect/" + kModuleName);
  }
  // A shared libloopdetect: <libdir>/loopdetect/ beside it.
  Dl_info info{};
  if (::dladdr(&kAnchor, &info) && info.dli_fname && *info.dli_fname) {
    const std::string self = RealPath(info.dli_fname);
    if (!self.empty() && self != exe) out.push_back(Directory(self) + "/loopdetect/" + kModuleName);
  }
  if (*LOOPDETECT_CV_IO_INSTALL_PATH) out.push_back(LOOPDETECT_CV_IO_INSTALL_PATH);
  return out;
}

struct Loaded {
  const CvIoFunctions* functions = nullptr;
  std::string error;
};

const Loaded& Load() {
  // dlopen is process-wide, so is this: loaded once, never unloaded (the module's OpenCV
  // backends keep threads and static state).
  static const Loaded loaded = [] {
    Loaded l;
    std::string tried;
    for (const std::string& path : Candidates()) {
      void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!handle) {
        const char* e = ::dlerror();  // names the path
        tried += "\n  " + (e ? std::string(e) : path + ": cannot load");
        continue;
      }
      using Entry = const CvIoFunctions* (*)();
      auto entry = reinterpret_cast<Entry>(::dlsym(handle, kCvIoEntryPoint));
      const CvIoFunctions* f = entry ? entry() : nullptr;
      if (!f || f->abi_version != kCvIoAbiVersion) {
        tried += "\n  " + path + ": not a loopdetect_cv_io module of ABI version " + std::to_string(kCvIoAbiVersion);
        ::dlclose(handle);
        continue;
      }
      l.functions = f;
      return l;
    }
    l.error = std::string("OpenCV image/video I/O module ") + kModuleName +
              " not found (needed for video and for image formats other than PNG and JPEG; set "
              "LOOPDETECT_CV_IO_MODULE to its path); tried:" + tried;
    return l;
  }();
  return loaded;
}

}  // namespace

const CvIoFunctions& CvIo() {
  const Loaded& l = Load();
  if (!l.functions) throw IoError(l.error);
  return *l.functions;
}

bool CvIoAvailable(std::string* why) {
  const Loaded& l = Load();
  if (!l.functions && why) *why = l.error;
  return l.functions != nullptr;
}

}  // namespace loopdetect::internal
