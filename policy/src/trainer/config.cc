#include "policy/config.h"

#include <stdexcept>

namespace tra::policy {

std::string to_string(Method method) {
  switch (method) {
    case Method::kTra: return "tra";
    case Method::kGrif: return "grif";
    case Method::kGcbc: return "gcbc";
    case Method::kLcbc: return "lcbc";
    case Method::kAwr: return "awr";
  }
  return "?";
}

Method parse_method(const std::string& text) {
  for (const Method m : {Method::kTra, Method::kGrif, Method::kGcbc, Method::kLcbc, Method::kAwr}) {
    if (to_string(m) == text) return m;
  }
  throw std::invalid_argument("method '" + text + "': expected tra, grif, gcbc, lcbc or awr");
}

bool takes_language(Method method) { return method != Method::kGcbc; }
bool takes_goals(Method method) { return method != Method::kLcbc; }

void to_json(nlohmann::json& j, const TrainConfig& c) {
  j = {{"method", to_string(c.method)}, {"mode", to_string(c.mode)},
       {"image_size", c.image_size},
       {"latent", c.latent}, {"hidden", c.hidden},
       {"encoder_layers", c.encoder_layers}, {"head_layers", c.head_layers},
       {"word_embedding", c.word_embedding}, {"head_features", c.head_features},
       {"film", c.film}, {"head_remaining", c.head_remaining}, {"alpha", c.alpha},
       {"alpha_task", c.alpha_task}, {"gamma", c.gamma},
       {"temperature", c.temperature}, {"awr_beta", c.awr_beta},
       {"awr_max_weight", c.awr_max_weight}, {"weight_decay", c.weight_decay},
       {"state_noise", c.state_noise}, {"stitch", c.stitch}, {"batch", c.batch},
       {"per_episode", c.per_episode}, {"learning_rate", c.learning_rate},
       {"warmup_steps", c.warmup_steps}, {"lr_schedule", c.lr_schedule}, {"steps", c.steps},
       {"threads", c.threads}, {"seed", c.seed},
       {"checkpoint_every", c.checkpoint_every}, {"log_every", c.log_every}};
}

void from_json(const nlohmann::json& j, TrainConfig& c) {
  if (!j.is_object()) throw std::invalid_argument("config: expected a JSON object");
  auto read = [&](const char* key, auto& field) {
    if (!j.contains(key)) return;
    try {
      j.at(key).get_to(field);
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument(std::string("config: '") + key + "' has the wrong type");
    }
  };
  std::string method = to_string(c.method), mode = to_string(c.mode);
  read("method", method);
  read("mode", mode);
  c.method = parse_method(method);
  c.mode = parse_observation_mode(mode);
  read("image_size", c.image_size);
  read("latent", c.latent);
  read("hidden", c.hidden);
  read("encoder_layers", c.encoder_layers);
  read("head_layers", c.head_layers);
  read("word_embedding", c.word_embedding);
  read("head_features", c.head_features);
  read("film", c.film);
  read("head_remaining", c.head_remaining);
  read("alpha", c.alpha);
  read("alpha_task", c.alpha_task);
  read("gamma", c.gamma);
  read("temperature", c.temperature);
  read("awr_beta", c.awr_beta);
  read("awr_max_weight", c.awr_max_weight);
  read("weight_decay", c.weight_decay);
  read("state_noise", c.state_noise);
  read("stitch", c.stitch);
  read("batch", c.batch);
  read("per_episode", c.per_episode);
  read("learning_rate", c.learning_rate);
  read("warmup_steps", c.warmup_steps);
  read("lr_schedule", c.lr_schedule);
  read("steps", c.steps);
  read("threads", c.threads);
  read("seed", c.seed);
  read("checkpoint_every", c.checkpoint_every);
  read("log_every", c.log_every);
}

}  // namespace tra::policy
