#include "policy/waypoints.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tra::policy {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// -log softmax of `logits` over the targets not left out (their cost stays infinite)
std::vector<double> costs_of(const std::vector<double>& logits, const std::vector<bool>& left_out) {
  double top = -kInfinity;
  for (std::size_t j = 0; j < logits.size(); ++j) {
    if (!left_out[j]) top = std::max(top, logits[j]);
  }
  double sum = 0.0;
  for (std::size_t j = 0; j < logits.size(); ++j) {
    if (!left_out[j]) sum += std::exp(logits[j] - top);
  }
  const double log_sum = top + std::log(sum);
  std::vector<double> costs(logits.size(), kInfinity);
  for (std::size_t j = 0; j < logits.size(); ++j) {
    if (!left_out[j]) costs[j] = log_sum - logits[j];
  }
  return costs;
}

void check_sizes(const std::vector<double>& from_now,
                 const std::vector<std::vector<double>>& between, const std::vector<bool>& skip) {
  const std::size_t k = between.size();
  if (from_now.size() != k + 1) {
    throw std::invalid_argument(
        "waypoints: " + std::to_string(from_now.size()) + " logits from the state now for " +
        std::to_string(k) + " candidates and the goal (expected " + std::to_string(k + 1) + ")");
  }
  for (std::size_t i = 0; i < k; ++i) {
    if (between[i].size() != k + 1) {
      throw std::invalid_argument("waypoints: candidate " + std::to_string(i) + " has " +
                                  std::to_string(between[i].size()) + " logits (expected " +
                                  std::to_string(k + 1) + ")");
    }
  }
  if (!skip.empty() && skip.size() != k) {
    throw std::invalid_argument("waypoints: " + std::to_string(skip.size()) + " skip flags for " +
                                std::to_string(k) + " candidates");
  }
}

}  // namespace

WaypointPath plan_waypoints(const std::vector<double>& from_now,
                            const std::vector<std::vector<double>>& between,
                            const WaypointOptions& options, const std::vector<bool>& skip) {
  check_sizes(from_now, between, skip);
  const std::size_t k = between.size();
  std::vector<bool> left_out(k + 1, false);  // over targets: the candidates, then the goal
  for (std::size_t i = 0; i < skip.size(); ++i) left_out[i] = skip[i];

  const std::vector<double> now = costs_of(from_now, left_out);
  std::vector<std::vector<double>> edge(k);
  for (std::size_t i = 0; i < k; ++i) {
    if (left_out[i]) continue;
    std::vector<bool> own = left_out;
    own[i] = true;
    edge[i] = costs_of(between[i], own);
  }

  WaypointPath path;
  path.direct_cost = now[k];
  path.cost = now[k];
  // reach[h][j]: the cheapest cost of arriving at candidate j as the (h + 1)th waypoint, and
  // from which candidate
  std::vector<std::vector<double>> reach(1, std::vector<double>(now.begin(), now.begin() + k));
  std::vector<std::vector<int>> from(1, std::vector<int>(k, -1));
  double best = kInfinity;
  int best_hops = -1, best_last = -1;
  for (int hops = 0; hops < options.max_waypoints; ++hops) {
    if (hops > 0) {
      std::vector<double> next(k, kInfinity);
      std::vector<int> via(k, -1);
      for (std::size_t i = 0; i < k; ++i) {
        if (left_out[i] || !std::isfinite(reach[hops - 1][i])) continue;
        for (std::size_t j = 0; j < k; ++j) {
          if (const double c = reach[hops - 1][i] + edge[i][j]; c < next[j]) {
            next[j] = c;
            via[j] = static_cast<int>(i);
          }
        }
      }
      reach.push_back(std::move(next));
      from.push_back(std::move(via));
    }
    for (std::size_t i = 0; i < k; ++i) {
      if (left_out[i]) continue;
      if (const double c = reach[hops][i] + edge[i][k]; c < best) {
        best = c;
        best_hops = hops;
        best_last = static_cast<int>(i);
      }
    }
  }
  if (best_hops < 0 || !(best + options.direct_margin < path.direct_cost)) return path;
  path.cost = best;
  for (int hops = best_hops, at = best_last; hops >= 0; at = from[hops][at], --hops) {
    path.waypoints.push_back(at);
  }
  std::reverse(path.waypoints.begin(), path.waypoints.end());
  return path;
}

WaypointPlanner::WaypointPlanner(WaypointOptions options) : options_(options) {
  if (options_.replan_every < 1 || options_.max_waypoints < 1 || !(options_.direct_margin >= 0.0)) {
    throw std::invalid_argument(
        "waypoints: replan_every and max_waypoints must be at least 1 and direct_margin at least "
        "0");
  }
}

int WaypointPlanner::step(int step, const std::function<WaypointGraph()>& graph_now) {
  switched_ = false;
  auto index_of = [](const std::vector<std::string>& labels, const std::string& label) {
    const auto it = std::find(labels.begin(), labels.end(), label);
    return it == labels.end() ? -1 : static_cast<int>(it - labels.begin());
  };
  if (started_ && step % options_.replan_every != 0) {
    return target_ == kGoalLabel ? -1 : index_of(path_labels_, target_);
  }
  const WaypointGraph graph = graph_now();
  const std::size_t k = graph.labels.size();
  if (!graph.here.empty() && graph.here.size() != k) {
    throw std::invalid_argument("waypoints: " + std::to_string(graph.here.size()) +
                                " reached flags for " + std::to_string(k) + " candidates");
  }
  bool reached = false;
  if (started_ && target_ != kGoalLabel) {
    const int at = index_of(graph.labels, target_);
    if (at < 0 || (!graph.here.empty() && graph.here[at])) {
      reached_.push_back(target_);
      reached = true;
    }
  }
  std::vector<bool> skip(k, false);
  for (std::size_t i = 0; i < k; ++i) skip[i] = index_of(reached_, graph.labels[i]) >= 0;
  path_ = plan_waypoints(graph.from_now, graph.between, options_, skip);
  path_labels_ = graph.labels;
  const int next = path_.waypoints.empty() ? -1 : path_.waypoints.front();
  const std::string next_label = next < 0 ? kGoalLabel : graph.labels[next];
  if (started_ && next_label == target_) return next;
  PlanEvent e;
  e.step = step;
  e.clause = static_cast<int>(events_.size());
  e.text = next_label;
  e.left = started_ ? target_ : "";
  e.reason = !started_ ? "start" : reached ? "reached" : next < 0 ? "straight" : "replanned";
  e.score = path_.cost;
  events_.push_back(std::move(e));
  target_ = next_label;
  started_ = switched_ = true;
  return next;
}

std::vector<std::vector<std::string>> WaypointPlanner::stages() const {
  std::vector<std::vector<std::string>> out;
  for (int w : path_.waypoints) out.push_back({path_labels_[w]});
  out.push_back({kGoalLabel});
  return out;
}

}  // namespace tra::policy
