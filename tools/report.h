// report.md: the page a user pastes into a paper or an issue (figures, metrics, timing, config).
#pragma once

#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/pr_curve.h"
#include "tools/run_outputs.h"

namespace loopdetect::cli {

void WriteRunReport(const std::string& out_dir, const RunConfig& config, const RunOutputs& outputs, std::size_t frames,
                    double wall_s);
void WriteSweepReport(const std::string& out_dir, const RunConfig& config, const std::vector<PrPoint>& points,
                      const PrSummary& summary, int shown_setting, double seconds);

}  // namespace loopdetect::cli
