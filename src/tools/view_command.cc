// craneguard view RUN_DIR: (re)writes RUN_DIR/viewer.html from the run folder and opens it in a
// browser, or serves the folder over HTTP for a browser elsewhere (an SSH tunnel, a container).

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "common/input_file.h"
#include "commands.h"
#include "craneguard/common/error.h"
#include "child_process.h"
#include "viewer_page.h"

namespace fs = std::filesystem;

namespace craneguard::tools {
namespace {

struct ViewArgs {
  std::string dir;
  std::size_t max_frames = 0;
  bool rebuild = false;
  bool no_open = false;
  int serve_port = -1;
  std::string address = "127.0.0.1";
};

void Run(const ViewArgs& args) {
  if (!internal::IsFolder(args.dir)) throw LoadError(args.dir, "not a folder (expected a run folder from `craneguard simulate -o`)");
  const std::string page = (fs::absolute(args.dir) / "viewer.html").lexically_normal().string();
  if (args.rebuild || args.max_frames > 0 || !internal::PathExists(page)) {
    ViewerOptions options = ViewerOptionsFromEnvironment();
    if (args.max_frames > 0) options.max_frames = args.max_frames;
    WriteViewerPage(args.dir, options);
    std::cerr << "wrote " << page << "\n";
  }
  if (args.serve_port >= 0) {
    // Python's standard http.server serves the folder; it stays in the foreground until Ctrl-C.
    const std::string port = std::to_string(args.serve_port);
    std::cerr << "serving " << args.dir << " at http://" << args.address << ":" << port << "/viewer.html (Ctrl-C stops)\n";
    execlp("python3", "python3", "-m", "http.server", "--bind", args.address.c_str(), "--directory", args.dir.c_str(),
           port.c_str(), static_cast<char*>(nullptr));
    throw LoadError("python3", "cannot start python3 -m http.server to serve the page");
  }
  const bool desktop = std::getenv("DISPLAY") != nullptr || std::getenv("WAYLAND_DISPLAY") != nullptr;
  if (!args.no_open && desktop) {
    // No shell: a folder named with a quote and a ';' ran what followed it as a command.
    if (StartProgram({"xdg-open", page})) {
      std::cout << "opened " << page << "\n";
      return;
    }
  }
  std::cout << "open file://" << page << " in a browser (or serve it: craneguard view " << args.dir << " --serve 8000)\n";
}

}  // namespace

void AddViewCommand(CLI::App* app) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app->add_subcommand("view", "Open a run folder's 3D viewer (viewer.html), writing it when needed");
  cmd->add_option("run_dir", args->dir, "Run folder written by `craneguard simulate -o`")->required();
  cmd->add_option("--max-frames", args->max_frames, "Rewrite the page showing at most N frames (default 2000)")
      ->check(CLI::Range(std::size_t{2}, std::size_t{1000000}));
  cmd->add_flag("--rebuild", args->rebuild, "Rewrite viewer.html from the run folder's files");
  cmd->add_flag("--no-open", args->no_open, "Only write the page; print its path");
  cmd->add_option("--serve", args->serve_port, "Serve the run folder over HTTP on this port instead of opening a browser")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--address", args->address, "Address --serve binds to")->capture_default_str();
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
