// vvs-keygen: writes a new pre-shared key file (mode 0600, written atomically)
// for the host <-> controller link, and prints its key id.
#include <cstdio>
#include <filesystem>

#include <CLI/CLI.hpp>

#include "proto/shared_key.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Write a new pre-shared key for the vision-server <-> servo-controller link."};
  std::filesystem::path out;
  bool force = false;
  app.add_option("file", out, "key file to write (mode 0600)")->required();
  app.add_flag("--force", force, "replace an existing key file");
  CLI11_PARSE(app, argc, argv);

  try {
    if (std::filesystem::exists(out) && !force) {
      std::fprintf(stderr, "vvs-keygen: %s exists; pass --force to replace it\n", out.c_str());
      return 1;
    }
    const auto key = vvs::proto::SharedKey::generate();
    key.save(out);
    std::printf("wrote %s (key id %08x); copy it to both machines with mode 0600\n", out.c_str(),
                key.id());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-keygen: %s\n", e.what());
    return 1;
  }
  return 0;
}
