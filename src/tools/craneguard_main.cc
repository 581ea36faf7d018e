// craneguard: the command-line front end. Errors print one line naming the file and exit 1.

#include <iostream>

#include "commands.h"
#include "error_format.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

int main(int argc, char** argv) {
  CLI::App app{"craneguard: distance queries and collision avoidance for hydraulic cranes"};
  app.require_subcommand(1);
  craneguard::tools::AddModelInfoCommand(&app);
  craneguard::tools::AddSampleCommand(&app);
  craneguard::tools::AddScanCommand(&app);
  craneguard::tools::AddQueryCommand(&app);
  craneguard::tools::AddValidateCommand(&app);
  craneguard::tools::AddSimulateCommand(&app);
  craneguard::tools::AddBenchCommand(&app);
  craneguard::tools::AddServeCommand(&app);
  craneguard::tools::AddClientCommands(&app);
  craneguard::tools::AddMergeSweepCommand(&app);
  craneguard::tools::AddCampaignCommand(&app);
  craneguard::tools::AddViewCommand(&app);
  craneguard::tools::AddHydraulicsCommand(&app);
  // A command never overwrites a file it read (by identity: hard links and other names too).
  craneguard::TrackInputs();
  // CLI11 calls an unknown first word only "a subcommand is required": name it and the choices.
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known = known || sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "craneguard: error: unknown command '" << argv[1] << "' (commands: " << names << ")\n";
      return 1;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11's own message names the option; it gets the one-line format and status 1 like every
    // other error, not CLI11's exit codes 104–114.
    std::cerr << "craneguard: error: " << craneguard::tools::OneLine(e.what())
              << " (see: craneguard " << craneguard::tools::SubcommandName(app) << "--help)\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "craneguard: error: " << craneguard::tools::SubcommandName(app) << "ran out of memory\n";
    return 1;
  } catch (const craneguard::LoadError& e) {
    std::cerr << "craneguard: error: " << craneguard::tools::OneLine(e.what()) << "\n";
    return 1;
  } catch (const craneguard::ArgumentError& e) {
    std::cerr << "craneguard: error: " << craneguard::tools::OneLine(e.what()) << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "craneguard: error: " << craneguard::tools::OneLine(e.what()) << "\n";
    return 1;
  } catch (...) {
    std::cerr << "craneguard: error: " << craneguard::tools::SubcommandName(app) << "failed with an unknown exception\n";
    return 1;
  }
  return 0;
}
