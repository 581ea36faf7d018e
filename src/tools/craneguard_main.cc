// craneguard: the command-line front end. Errors print one line naming the file and exit 1.

#include <iostream>
#include <string>

#include "command_help.h"
#include "commands.h"
#include "data_paths.h"
#include "error_format.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/io/atomic_output.h"

namespace {

// What `craneguard --help` says after the commands: examples, where the bundled data and the
// plugins are found (the folders this installation uses), the environment, the exit status.
std::string HelpFooter() {
  const std::string data = craneguard::tools::DataDir();
  std::string plugins;
  for (const auto& dir : craneguard::BackendRegistry::DefaultSearchPath()) plugins += "\n    " + dir;
  return "\nExamples:\n"
         "  craneguard model-info my_crane.urdf                      joints, limits, meshes\n"
         "  craneguard simulate " + data + "/scenarios/paper.yaml -o run\n"
         "                                                           the paper's scenario, logs and plots in run/\n"
         "  craneguard view run                                      the run in the browser\n"
         "  craneguard COMMAND --help                                a command's options\n"
         "\nFiles:\n"
         "  " + data + "\n"
         "    the bundled cranes (models/), scenes (models/scenes/), scenarios (scenarios/) and server\n"
         "    configurations (configs/): the commands' default paths. Keys of scenario and scene files:\n"
         "    docs/scenario.md (installed in share/doc/craneguard beside share/craneguard).\n"
         "  distance backend plugins (libcraneguard_backend_NAME.so), searched in:" + plugins + "\n"
         "\nEnvironment:\n"
         "  CRANEGUARD_DATA_DIR     use this data folder instead\n"
         "  CRANEGUARD_PLUGIN_PATH  folders (separated by :) searched for plugins first\n"
         "  ROS_PACKAGE_PATH        folders searched for the packages of package:// URIs in URDFs\n"
         "\nExit status: 0 on success; 1 on any error, with one line on stderr:\n"
         "  craneguard: error: WHERE: what is wrong   (WHERE names the file, line or key, or the option)\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"craneguard: distance queries and collision avoidance for hydraulic cranes"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "craneguard " CRANEGUARD_VERSION);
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
  craneguard::tools::AddCommandHelp(&app);
  app.footer(HelpFooter);  // after the commands: theirs keep their own help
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
