// craneguard: the command-line front end. Errors print one line naming the file and exit 1.

#include <iostream>

#include "commands.h"
#include "craneguard/common/error.h"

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
  craneguard::tools::AddViewCommand(&app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const craneguard::LoadError& e) {
    std::cerr << "craneguard: error: " << e.what() << "\n";
    return 1;
  } catch (const craneguard::ArgumentError& e) {
    std::cerr << "craneguard: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "craneguard: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
