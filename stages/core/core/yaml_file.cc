#include "core/yaml_file.h"

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap::internal {

YAML::Node LoadYamlFile(const std::string& path) {
  OpenInput(path);  // a regular file that opens (a FIFO would block the parser)
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw IoError(path, "cannot open for reading");
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, "invalid YAML: " + e.msg);
  }
}

}  // namespace seamap::internal
