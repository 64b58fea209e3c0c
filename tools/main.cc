// loopdetect: online visual loop-closure detection. See README.md for the commands.
#include <iostream>

#include "loopdetect/errors.h"
#include "tools/commands.h"

int main(int argc, char** argv) {
  using namespace loopdetect::cli;
  CLI::App app{"loopdetect: online visual loop-closure detection with binary bags of words"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "loopdetect 0.1.0");
  Action action;
  AddVocabCommands(app, &action);
  AddRunCommand(app, &action);
  AddSweepCommand(app, &action);
  AddBenchCommand(app, &action);
  AddGtCommand(app, &action);
  AddRetrievalCommand(app, &action);
  AddBenchmarkCommand(app, &action);
  AddOdometryCommand(app, &action);
  AddPosegraphCommand(app, &action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::CallForVersion&) {
    std::cout << "loopdetect 0.1.0\n";
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << "\n";
    // Show the usage of the sub-command that failed to parse, or the top level.
    const CLI::App* failed = &app;
    for (const CLI::App* sub = &app; sub;) {
      failed = sub;
      const auto chosen = sub->get_subcommands();
      sub = chosen.empty() ? nullptr : chosen.front();
    }
    std::cerr << failed->help();
    return kExitUsage;
  }
  if (!action) {
    std::cerr << app.help();
    return kExitUsage;
  }
  try {
    return action();
  } catch (const loopdetect::InvalidArgumentError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const loopdetect::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}
