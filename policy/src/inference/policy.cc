#include "policy/policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

#include <Eigen/Core>

#include <torch/torch.h>

#include "policy/instruction_plan.h"
#include "policy/lexicon.h"
#include "policy/observation.h"
#include "policy/vocabulary.h"
#include "sim/episodes/object_state.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"
#include "trainer/checkpoint_file.h"
#include "trainer/tensors.h"

namespace tra::policy {

void set_torch_threads(int threads) { torch::set_num_threads(std::max(1, threads)); }

namespace {
torch::Tensor unit_rows(const torch::Tensor& rows) {
  namespace F = torch::nn::functional;
  return F::normalize(rows, F::NormalizeFuncOptions().dim(1));
}
}  // namespace

struct Policy::Impl {
  LoadedCheckpoint checkpoint;
  InferenceOptions options;
  Vocabulary vocabulary;
  const Lexicon* lexicon = nullptr;  // with InferenceOptions::wordnet, where WordNet opens
  // chaining: the scene's planner, its training instructions, the plan under way
  std::unique_ptr<InstructionPlanner> planner;
  std::vector<std::string> training_instructions;
  std::unique_ptr<ClauseChainer> chainer;
  // waypoints: the goal's own state while conditioned on one (state mode), the planner, and the
  // targets of its latest graph (each candidate's psi as the head reads it, then the goal's)
  std::map<std::string, std::string> instruction_of_task;
  struct RawState {
    sim::Proprio proprio;
    std::vector<double> objects;
  };
  std::optional<RawState> waypoint_goal;
  std::unique_ptr<WaypointPlanner> waypoint_planner;
  torch::Tensor target_z;
  // the checkpoint's end states, encoded once: phi (unit) and psi (as the head reads it)
  std::vector<std::string> end_labels;
  torch::Tensor end_phi, end_z;
  std::string acting_on;
  int steps = 0;  // act() calls since the conditioning
  std::map<std::string, torch::Tensor> unit_xi;  // xi(text), unit length, by text
  std::unique_ptr<StateObservation> observe;  // state mode
  // pixels mode: a world of the scene that takes each observed state, and its camera
  std::unique_ptr<sim::World> view;
  std::unique_ptr<sim::Renderer> renderer;
  torch::Tensor z;  // [1, *]: the conditioning as the head reads it
  std::string conditioning;

  bool pixels() const { return checkpoint.info.config.mode == ObservationMode::kPixels; }

  // xi(instruction) as the head reads it
  torch::Tensor encode(const std::string& instruction) {
    const CheckpointInfo& info = checkpoint.info;
    if (!takes_language(info.config.method)) {
      throw std::invalid_argument("policy '" + info.id + "' (" + to_string(info.config.method) +
                                  ") takes goals, not instructions");
    }
    torch::NoGradGuard no_grad;
    return checkpoint.model->encode_instruction(pad_tokens({vocabulary.encode(instruction, lexicon)}));
  }

  const torch::Tensor& unit_instruction(const std::string& text) {
    auto it = unit_xi.find(text);
    if (it == unit_xi.end()) it = unit_xi.emplace(text, unit_rows(encode(text))).first;
    return it->second;
  }

  bool has_representations() const {
    const Method m = checkpoint.info.config.method;
    return m != Method::kGcbc && m != Method::kLcbc;
  }

  // The critic a chained plan asks about the state now: phi(s) . xi(c) and psi(s) . xi(c).
  class Critic final : public ClauseCritic {
   public:
    // the proprio's gripper opening (0 closed, 1 open) above which nothing is held
    static constexpr double kOpenHand = 0.95;  // holding the mushroom, it reads 0.80
    Critic(Impl& impl, const Observations& s, const sim::Proprio& proprio)
        : impl_(impl), s_(s), open_(proprio[6] >= kOpenHand) {}
    bool hand_open() override { return open_; }
    std::vector<double> reachability(const std::vector<std::string>& clauses) override {
      if (!phi_.defined()) phi_ = unit_rows(impl_.checkpoint.model->encode_state(s_).code);
      return scores(phi_, clauses);
    }
    std::vector<double> outcome(const std::vector<std::string>& sentences) override {
      if (!psi_.defined()) psi_ = unit_rows(impl_.checkpoint.model->encode_goal(s_));
      return scores(psi_, sentences);
    }

   private:
    std::vector<double> scores(const torch::Tensor& code, const std::vector<std::string>& texts) {
      std::vector<double> out;
      for (const auto& t : texts) out.push_back((code * impl_.unit_instruction(t)).sum().item<double>());
      return out;
    }
    Impl& impl_;
    const Observations& s_;
    bool open_;
    torch::Tensor phi_, psi_;
  };

  // a new conditioning: z and what it is, and no plan under way until one is made
  void condition(torch::Tensor code, std::string kind, std::string instruction) {
    z = std::move(code);
    conditioning = std::move(kind);
    acting_on = std::move(instruction);
    steps = 0;
    chainer.reset();
    waypoint_goal.reset();
    waypoint_planner.reset();
  }

  bool plans_waypoints() const {
    return options.waypoints && has_representations() && !pixels() &&
           takes_goals(checkpoint.info.config.method);
  }

  // a goal in state mode: waypoints are planned from the first state acted on
  void plan_towards(const sim::Proprio& proprio, const std::vector<double>& objects) {
    if (!plans_waypoints()) return;
    waypoint_goal = RawState{proprio, objects};
    waypoint_planner = std::make_unique<WaypointPlanner>(options.waypoint_options);
  }

  void encode_end_states() {
    const EndStates& ends = checkpoint.end_states;
    if (ends.empty() || !plans_waypoints()) return;
    for (const auto& task : ends.tasks) {
      const auto it = instruction_of_task.find(task);
      end_labels.push_back("the end of: " + (it == instruction_of_task.end() ? task : it->second));
    }
    torch::NoGradGuard no_grad;
    const Observations rows = checkpoint.model->observe(ends.observations);
    end_phi = unit_rows(checkpoint.model->encode_state(rows).code);
    end_z = checkpoint.model->encode_goal(rows);
  }

  // The candidates as they stand at the state now, the critic's logits between them and from
  // the state now, and which end state the state now looks like. The candidates: the
  // checkpoint's end states, and the state now with one object moved to where the goal has
  // it, the arm as the goal has it (a demonstration's end leaves the arm over what it put down;
  // psi never saw the arm at home in a goal).
  WaypointGraph waypoint_graph(const Observations& s, const sim::Proprio& proprio,
                               const std::vector<double>& objects) {
    const RawState& goal = *waypoint_goal;
    WaypointGraph graph;
    graph.labels = end_labels;
    std::vector<float> rows;
    constexpr double kMovedM = 0.02;  // a drawer: 0.02 of its value
    for (const auto& field : observe->layout().fields) {
      double moved = 0.0;
      for (int at : field.position_offsets) {
        moved = std::max(moved, (Eigen::Vector3d(goal.objects.data() + at) -
                                 Eigen::Vector3d(objects.data() + at)).norm());
      }
      if (field.position_offsets.empty()) {
        for (int i = field.offset; i < field.offset + field.size; ++i) {
          moved = std::max(moved, std::abs(goal.objects[i] - objects[i]));
        }
      }
      if (moved <= kMovedM) continue;
      std::vector<double> one_moved = objects;
      std::copy(goal.objects.begin() + field.offset, goal.objects.begin() + field.offset + field.size,
                one_moved.begin() + field.offset);
      const std::vector<float> row = (*observe)(goal.proprio, one_moved);
      rows.insert(rows.end(), row.begin(), row.end());
      graph.labels.push_back(field.object + " where the goal has it");
    }
    const std::vector<float> goal_row = (*observe)(goal.proprio, goal.objects);
    rows.insert(rows.end(), goal_row.begin(), goal_row.end());
    PolicyModel& model = checkpoint.model;
    const long made = static_cast<long>(rows.size()) / checkpoint.info.observation_size;
    const Observations targets = model->observe(
        torch::tensor(rows, torch::kFloat).reshape({made, checkpoint.info.observation_size}));
    torch::Tensor phi = unit_rows(model->encode_state(targets).code).slice(0, 0, made - 1);
    target_z = model->encode_goal(targets);
    if (end_z.defined()) {
      phi = torch::cat({end_phi, phi});
      target_z = torch::cat({end_z, target_z});
    }
    const torch::Tensor psi = unit_rows(target_z);
    const double scale = model->temporal_scale().item<double>();
    auto rows_of = [](const torch::Tensor& m) {
      const torch::Tensor c = m.contiguous();
      const auto a = c.accessor<float, 2>();
      std::vector<std::vector<double>> out(static_cast<std::size_t>(c.size(0)));
      for (long i = 0; i < c.size(0); ++i) {
        for (long j = 0; j < c.size(1); ++j) out[i].push_back(a[i][j]);
      }
      return out;
    };
    graph.between = rows_of(torch::matmul(phi, psi.t()) * scale);
    graph.from_now =
        rows_of(torch::matmul(unit_rows(model->encode_state(s).code), psi.t()) * scale).front();
    // the state now is an end state when its own psi is nearest that one's, the hand open
    graph.here.assign(graph.labels.size(), false);
    if (proprio[6] >= Critic::kOpenHand && !end_labels.empty()) {
      const long nearest = torch::matmul(unit_rows(model->encode_goal(s)), psi.t()).argmax(1).item<long>();
      if (nearest < static_cast<long>(end_labels.size())) graph.here[nearest] = true;
    }
    return graph;
  }

  // before each action: the chained plan moves on where its critic says so, and a goal's
  // waypoints are planned again where they are due; `objects` is the state mode's object state
  void advance_plan(const Observations& s, const sim::Proprio& proprio,
                    const std::vector<double>* objects) {
    if (chainer) {
      Critic critic(*this, s, proprio);
      const std::string& clause = chainer->step(steps, critic);
      if (chainer->switched()) {
        z = encode(clause);
        acting_on = clause;
      }
    }
    if (waypoint_planner && objects) {
      const int target = waypoint_planner->step(
          steps, [&] { return waypoint_graph(s, proprio, *objects); });
      if (waypoint_planner->switched()) {
        const long row = target < 0 ? target_z.size(0) - 1 : target;
        z = target_z.slice(0, row, row + 1);
        acting_on = waypoint_planner->target();
      }
    }
    ++steps;
  }

  Observations observation(const sim::Proprio& proprio, const std::vector<double>& objects) {
    const std::vector<float> row = (*observe)(proprio, objects);
    return checkpoint.model->observe(torch::tensor(row, torch::kFloat).unsqueeze(0));
  }

  Observations observation(const sim::World& world) {
    if (!pixels()) return observation(world.proprio(), sim::object_state(world));
    const CheckpointInfo& info = checkpoint.info;
    view->restore_state(world.save_state());
    return observation(renderer->render(view->data(), kPolicyCamera, info.frame_size, info.frame_size),
                       world.proprio());
  }

  // pixels mode: a frame of the policy's camera at the checkpoint's frame size, and the proprio
  Observations observation(const sim::Image& frame, const sim::Proprio& proprio) {
    const int size = checkpoint.info.config.image_size;
    std::vector<std::uint8_t> image = downsample(frame, size);
    const std::vector<float> vector(proprio.begin(), proprio.end());
    return checkpoint.model->observe(torch::tensor(vector, torch::kFloat).unsqueeze(0),
                                     image_tensor(image.data(), 1, size));
  }
};

Policy::Policy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Policy::~Policy() = default;

std::unique_ptr<Policy> Policy::load(const std::filesystem::path& path, const std::string& scene,
                                     const InferenceOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->checkpoint = load_checkpoint(path);
  impl->options = options;
  const CheckpointInfo& info = impl->checkpoint.info;
  if (!scene.empty() && info.scene != scene) {
    throw std::invalid_argument("checkpoint '" + path.string() + "' was trained on scene '" +
                                info.scene + "', not '" + scene + "'");
  }
  const sim::Scene trained_on = sim::load_scene(info.scene);
  if (impl->pixels()) {
    if (info.observation_size != 7 || info.frame_size < info.config.image_size) {
      throw std::invalid_argument("checkpoint '" + path.string() + "': a pixels policy of " +
                                  std::to_string(info.observation_size) + " proprio values and " +
                                  std::to_string(info.frame_size) + "-pixel frames for " +
                                  std::to_string(info.config.image_size) + "-pixel images");
    }
    impl->view = std::make_unique<sim::World>(trained_on);
    try {
      impl->renderer = std::make_unique<sim::Renderer>(impl->view->model());
    } catch (const std::exception& e) {
      throw std::invalid_argument("checkpoint '" + path.string() +
                                  "': a pixels policy needs a renderer: " + e.what());
    }
  } else {
    impl->observe = std::make_unique<StateObservation>(trained_on);
    if (impl->observe->size() != info.observation_size) {
      throw std::invalid_argument("checkpoint '" + path.string() + "' sees " +
                                  std::to_string(info.observation_size) +
                                  " values per observation; scene '" + info.scene + "' now has " +
                                  std::to_string(impl->observe->size()));
    }
  }
  impl->vocabulary = Vocabulary::from_words(info.vocabulary);
  if (options.wordnet) impl->lexicon = Lexicon::wordnet();  // without WordNet: plain words
  const std::vector<sim::Task> tasks =
      sim::scene_has_tasks(info.scene) ? sim::load_tasks(trained_on) : std::vector<sim::Task>{};
  for (const auto& t : tasks) impl->instruction_of_task[t.id] = t.instruction;
  if (options.chain && impl->has_representations() && !tasks.empty()) {
    impl->planner = std::make_unique<InstructionPlanner>(trained_on, tasks, impl->lexicon);
    for (const auto& t : tasks) {
      if (std::find(info.tasks.begin(), info.tasks.end(), t.id) != info.tasks.end()) {
        impl->training_instructions.push_back(t.instruction);
      }
    }
  }
  impl->encode_end_states();
  return std::unique_ptr<Policy>(new Policy(std::move(impl)));
}

const CheckpointInfo& Policy::info() const { return impl_->checkpoint.info; }
const InferenceOptions& Policy::options() const { return impl_->options; }
const ClauseChainer* Policy::chain() const { return impl_->chainer.get(); }
const WaypointPlanner* Policy::waypoints() const { return impl_->waypoint_planner.get(); }
const std::string& Policy::acting_on() const { return impl_->acting_on; }
const std::string& Policy::conditioning() const { return impl_->conditioning; }

void Policy::require_goals() const {
  if (!takes_goals(info().config.method)) {
    throw std::invalid_argument("policy '" + info().id + "' (" + to_string(info().config.method) +
                                ") takes instructions, not goals");
  }
}

void Policy::condition_on_instruction(const std::string& instruction) {
  impl_->condition(impl_->encode(instruction), "language", instruction);
  if (impl_->planner) {
    InstructionPlan plan = impl_->planner->plan(instruction);
    if (plan.composite()) {
      impl_->chainer = std::make_unique<ClauseChainer>(std::move(plan), impl_->training_instructions,
                                                       impl_->options.chain_options);
    }
  }
}

void Policy::condition_on_goal(const sim::Proprio& proprio, const std::vector<double>& objects) {
  require_goals();
  if (impl_->pixels()) {
    throw std::invalid_argument("policy '" + info().id +
                                "' sees pixels: give it a goal world to render, not a goal state");
  }
  torch::NoGradGuard no_grad;
  impl_->condition(impl_->checkpoint.model->encode_goal(impl_->observation(proprio, objects)), "goal", "");
  impl_->plan_towards(proprio, objects);
}

void Policy::condition_on_goal(const sim::World& goal) {
  require_goals();
  torch::NoGradGuard no_grad;
  impl_->condition(impl_->checkpoint.model->encode_goal(impl_->observation(goal)), "goal", "");
  if (!impl_->pixels()) impl_->plan_towards(goal.proprio(), sim::object_state(goal));
}

void Policy::condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio) {
  require_goals();
  if (!impl_->pixels()) {
    throw std::invalid_argument("policy '" + info().id +
                                "' sees the state, not pixels: give it a goal state, not an image");
  }
  const int size = info().frame_size;
  if (image.width != size || image.height != size) {
    throw std::invalid_argument("policy '" + info().id + "': the goal image is " +
                                std::to_string(image.width) + "x" + std::to_string(image.height) +
                                ", and it sees " + std::to_string(size) + "x" +
                                std::to_string(size) + " " + kPolicyCamera + " frames");
  }
  torch::NoGradGuard no_grad;
  impl_->condition(impl_->checkpoint.model->encode_goal(impl_->observation(image, proprio)), "goal", "");
}

sim::Action Policy::act(const sim::World& world) {
  if (!impl_->z.defined()) {
    throw std::runtime_error("policy '" + info().id + "': no instruction or goal to act on");
  }
  torch::NoGradGuard no_grad;
  if (impl_->pixels()) {
    const Observations s = impl_->observation(world);
    impl_->advance_plan(s, world.proprio(), nullptr);
    return act_on(s, world.options().action_limits);
  }
  const std::vector<double> objects = sim::object_state(world);
  const Observations s = impl_->observation(world.proprio(), objects);
  impl_->advance_plan(s, world.proprio(), &objects);
  return act_on(s, world.options().action_limits);
}

sim::Action Policy::act(const sim::Proprio& proprio, const std::vector<double>& object_state,
                        const sim::Image* frame, const sim::ActionLimits& limits) {
  if (!impl_->z.defined()) {
    throw std::runtime_error("policy '" + info().id + "': no instruction or goal to act on");
  }
  torch::NoGradGuard no_grad;
  if (impl_->pixels()) {
    const int size = info().frame_size;
    if (!frame || frame->width != size || frame->height != size) {
      throw std::invalid_argument("policy '" + info().id + "' sees " + std::to_string(size) + "x" +
                                  std::to_string(size) + " " + kPolicyCamera + " frames" +
                                  (frame ? ", not " + std::to_string(frame->width) + "x" +
                                               std::to_string(frame->height)
                                         : std::string(", and none was given")));
    }
    const Observations s = impl_->observation(*frame, proprio);
    impl_->advance_plan(s, proprio, nullptr);
    return act_on(s, limits);
  }
  const Observations s = impl_->observation(proprio, object_state);
  impl_->advance_plan(s, proprio, &object_state);
  return act_on(s, limits);
}

sim::Action Policy::act_on(const Observations& s, const sim::ActionLimits& limits) {
  PolicyModel& model = impl_->checkpoint.model;
  const torch::Tensor raw = model->denormalise_action(model->act(model->encode_state(s), impl_->z));
  const auto a = raw.accessor<float, 2>();
  sim::Action action{};
  for (std::size_t i = 0; i < 7; ++i) action[i] = a[0][static_cast<long>(i)];
  if (const int bad = sim::first_non_finite(action); bad >= 0) {
    throw std::runtime_error("policy '" + info().id + "': action component " +
                             std::to_string(bad) + " is not finite");
  }
  return sim::clamp_motion(action, limits);
}

double Policy::alignment(const sim::World& world) {
  if (!impl_->z.defined() || !impl_->has_representations()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  torch::NoGradGuard no_grad;
  namespace F = torch::nn::functional;
  const torch::Tensor phi = impl_->checkpoint.model->encode_state(impl_->observation(world)).code;
  return F::cosine_similarity(phi, impl_->z, F::CosineSimilarityFuncOptions().dim(1))
      .item<double>();
}

namespace {
std::vector<float> unit_vector(const torch::Tensor& row) {
  const torch::Tensor unit = unit_rows(row).contiguous();
  return {unit.data_ptr<float>(), unit.data_ptr<float>() + unit.numel()};
}
}  // namespace

std::vector<float> Policy::goal_representation(const sim::World& goal) {
  if (!impl_->has_representations()) return {};
  torch::NoGradGuard no_grad;
  return unit_vector(impl_->checkpoint.model->encode_goal(impl_->observation(goal)));
}

std::vector<float> Policy::instruction_representation(const std::string& instruction) {
  return unit_vector(impl_->encode(instruction));
}

std::vector<float> Policy::state_representation(const sim::World& world) {
  if (!impl_->has_representations()) return {};
  torch::NoGradGuard no_grad;
  return unit_vector(impl_->checkpoint.model->encode_state(impl_->observation(world)).code);
}

}  // namespace tra::policy
