// The DDS flags of the executables (CLI11, header-only): --run-id,
// --dds-domain, --dds-profile, --dds-discovery-server, --dds-peers,
// --dds-interface, --dds-security, --dds-identity and --dds-insecure into
// ParticipantOptions.
#pragma once

#include <CLI/CLI.hpp>

#include "common/dds/participant.h"
#include "common/errors.h"

namespace attractor::dds {

// A CLI11 check that runs parse (which throws InputError) on the value.
template <class Parse>
CLI::Validator ParsedBy(Parse parse, const std::string& name) {
  return CLI::Validator(
      [parse](std::string& value) -> std::string {
        try {
          parse(value);
        } catch (const InputError& e) {
          return e.what();
        }
        return {};
      },
      "", name);
}

// Returns the --run-id option (the caller may make it required).
inline CLI::Option* AddParticipantFlags(CLI::App* app, ParticipantOptions& p,
                                        const std::string& run_id_help) {
  CLI::Option* run_id = app->add_option("--run-id", p.run_id, run_id_help);
  app->add_option("--dds-domain", p.domain_id, "DDS domain id (--domain is the sampling domain)")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  CLI::Option* profile =
      app->add_option("--dds-profile", p.profile_file,
                      "Fast DDS XML profile (default: built-in loopback-only participant)")
          ->type_name("FILE");
  CLI::Option* servers =
      app->add_option("--dds-discovery-server", p.discovery_servers,
                      "multi-host: be a client of this Fast DDS discovery server, or of two "
                      "redundant ones (fast-discovery-server -i 0 / -i 1, in that order); UDPv4 "
                      "only on --dds-interface, no shared memory, no multicast")
          ->type_name("ADDR:PORT[,ADDR:PORT]")
          ->check(ParsedBy(ParseDiscoveryServers, "discovery servers"))
          ->excludes(profile);
  CLI::Option* peers =
      app->add_option("--dds-peers", p.peers,
                      "multi-host without a discovery server (secured runs): simple discovery by "
                      "unicast to these hosts only; UDPv4 only on --dds-interface, no shared "
                      "memory, no multicast")
          ->type_name("ADDR[,ADDR...]")
          ->check(ParsedBy(ParsePeers, "peer hosts"))
          ->excludes(profile)
          ->excludes(servers);
  CLI::Option* iface =
      app->add_option("--dds-interface", p.interface_address,
                      "with --dds-discovery-server or --dds-peers: this host's IPv4 address, "
                      "used and announced instead of 127.0.0.1")
          ->type_name("ADDR");
  servers->needs(iface);
  peers->needs(iface);
  CLI::Option* security =
      app->add_option("--dds-security", p.security_dir,
                      "DDS Security credentials (deploy/security init DIR): authenticate, "
                      "access-control and encrypt this participant (README 'DDS Security')")
          ->type_name("DIR");
  app->add_option("--dds-identity", p.identity,
                  "with --dds-security: the identity in DIR to use (default: this process's "
                  "role: learner, evaluator, actor-<id>)")
      ->needs(security);
  app->add_option("--dds-max-message", p.max_message_bytes,
                  "with --dds-discovery-server or --dds-peers: the largest UDP datagram (default "
                  "65500); larger samples go as fragments of this size (lossy links: 1472, one "
                  "frame each)")
      ->type_name("BYTES")
      ->check(CLI::Range(1024, 65500))
      ->needs(iface);
  app->add_option("--dds-heartbeat", p.heartbeat_seconds,
                  "with --dds-discovery-server or --dds-peers: reliable writers' heartbeat "
                  "period (default 3 s); shorter repairs lost fragments sooner on lossy links")
      ->type_name("SECONDS")
      ->check(CLI::Range(0.01, 60.0))
      ->needs(iface);
  app->add_flag("--dds-insecure", p.insecure,
                "multi-host without credentials: accept that anyone who reaches these hosts can "
                "read and write the run (refused otherwise)")
      ->excludes(security);
  return run_id;
}

}  // namespace attractor::dds
