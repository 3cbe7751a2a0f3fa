#include "objectives/losses.h"

#include "objectives/infonce.h"

namespace tra::policy {
namespace {

// -log of a unit-variance Gaussian up to a constant, per element
torch::Tensor squared_error(const torch::Tensor& predicted, const torch::Tensor& target) {
  return 0.5 * (predicted - target).pow(2).sum(1);
}

}  // namespace

LossTerms method_loss(PolicyModel& model, const TensorBatch& b) {
  const TrainConfig& c = model->config();
  LossTerms terms;
  const EncodedState state = model->encode_state(b.observations);
  switch (c.method) {
    case Method::kGcbc: {
      terms.bc_goal = squared_error(model->act(state, model->encode_goal(b.futures)), b.actions).mean();
      terms.total = terms.bc_goal;
      return terms;
    }
    case Method::kLcbc: {
      const torch::Tensor language = model->encode_instruction(b.tokens);
      terms.bc_language = squared_error(model->act(state, language), b.actions).mean();
      terms.total = terms.bc_language;
      return terms;
    }
    default: break;
  }

  const torch::Tensor language = model->encode_instruction(b.tokens);
  const torch::Tensor goal = model->encode_goal(b.goals);
  const torch::Tensor future = model->encode_goal(b.futures);
  const InfoNceResult task =
      symmetric_infonce(goal, language, model->task_scale(), same_label_pairs(b.tasks));
  terms.nce_task = task.loss;
  terms.accuracy_task = task.accuracy;
  torch::Tensor total = c.alpha_task * task.loss;

  if (c.method == Method::kAwr) {
    // the advantage: how much the step makes the final goal easier to pick out from phi
    torch::Tensor weights;
    {
      torch::NoGradGuard no_grad;
      const torch::Tensor exclude = same_label_pairs(b.episodes);
      const torch::Tensor now =
          symmetric_infonce(state.code, goal, model->temporal_scale(), exclude).row_loss;
      const torch::Tensor next = symmetric_infonce(model->encode_state(b.next_observations).code, goal,
                                                   model->temporal_scale(), exclude)
                                     .row_loss;
      weights = ((now - next) / c.awr_beta).exp().clamp_max(c.awr_max_weight);
    }
    terms.awr_weight = weights.mean();
    terms.bc_language = (weights * squared_error(model->act(state, language), b.actions)).mean();
    terms.bc_goal = (weights * squared_error(model->act(state, goal), b.actions)).mean();
  } else {
    terms.bc_language = squared_error(model->act(state, language), b.actions).mean();
    terms.bc_goal = squared_error(model->act(state, future), b.actions).mean();
  }
  total = total + terms.bc_language + terms.bc_goal;

  if (c.method == Method::kTra || c.method == Method::kAwr) {
    const InfoNceResult temporal = symmetric_infonce(state.code, future, model->temporal_scale());
    terms.nce_temporal = temporal.loss;
    terms.accuracy_temporal = temporal.accuracy;
    total = total + c.alpha * temporal.loss;
  }
  terms.total = total;
  return terms;
}

}  // namespace tra::policy
