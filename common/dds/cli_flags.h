// The DDS flags of the executables (CLI11, header-only): --run-id,
// --dds-domain and --dds-profile into ParticipantOptions.
#pragma once

#include <CLI/CLI.hpp>

#include "common/dds/participant.h"

namespace attractor::dds {

// Returns the --run-id option (the caller may make it required).
inline CLI::Option* AddParticipantFlags(CLI::App* app, ParticipantOptions& p,
                                        const std::string& run_id_help) {
  CLI::Option* run_id = app->add_option("--run-id", p.run_id, run_id_help);
  app->add_option("--dds-domain", p.domain_id, "DDS domain id (--domain is the sampling domain)")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app->add_option("--dds-profile", p.profile_file,
                  "Fast DDS XML profile (default: built-in loopback-only participant)")
      ->type_name("FILE");
  return run_id;
}

}  // namespace attractor::dds
