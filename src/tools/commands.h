#pragma once
// The craneguard command line: each subcommand registers its options and its action.

#include <CLI/CLI.hpp>

namespace craneguard::tools {

void AddModelInfoCommand(CLI::App* app);
void AddSampleCommand(CLI::App* app);
void AddScanCommand(CLI::App* app);
void AddQueryCommand(CLI::App* app);
void AddValidateCommand(CLI::App* app);
void AddBenchCommand(CLI::App* app);
void AddSimulateCommand(CLI::App* app);
void AddServeCommand(CLI::App* app);
void AddClientCommands(CLI::App* app);  // status, load, send-scan
void AddMergeSweepCommand(CLI::App* app);
void AddCampaignCommand(CLI::App* app);  // scene-family campaigns
void AddViewCommand(CLI::App* app);
void AddHydraulicsCommand(CLI::App* app);  // the hydraulics proof sweep

}  // namespace craneguard::tools
