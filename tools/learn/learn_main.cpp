// handeye-learn: trains any learner plugin from CSV files (paper A's offline
// training, or a user's recorded samples), predicts with a saved model, and
// describes one.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "config.hpp"
#include "csv.hpp"
#include "handeye/files.hpp"
#include "learner_plugin.hpp"
#include "plugin_loader.hpp"

namespace {

using handeye::CsvTable;

const char* const kFooter =
    "train: one update per row of --order (its column idx, 0-based rows of --data, in file\n"
    "order), or N epochs of the rows in an order shuffled with seed S (default 1 epoch, seed 1).\n"
    "It prints the local models per output and the training error (RMSE and nMSE per output).\n"
    "predict: reads the model's inputs from the columns of their names (or --inputs, in the\n"
    "model's input order) and writes them, then <output>_pred and <output>_conf for every row.\n"
    "Exit status: 0 done, 1 failed (data, parameters, model), 2 bad usage.";

int fail(const std::string& what) {
  std::fprintf(stderr, "handeye-learn: %s\n", what.c_str());
  return 1;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, sep)) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Args {
  std::string command, learner, params, data, inputs, outputs, order, save, model, out, plugin_path;
  std::vector<std::string> sets;
  long long epochs = 0, seed = 1;
  bool json = false;
};

int parse(int argc, char** argv, Args& a) {
  CLI::App app(
      "handeye-learn: trains any learner plugin from CSV files (paper A's offline training, or a "
      "user's recorded samples), predicts with a saved model, and describes one.",
      "handeye-learn");
  handeye::tools::configure(app);
  app.add_option("--plugin-path", a.plugin_path,
                 "where learner plugins are looked for, DIR[:DIR...]");
  app.require_subcommand(1);
  const auto whole = handeye::tools::whole_in;

  CLI::App* train = app.add_subcommand("train", "train a learner on a CSV file and save its model");
  train->add_option("--learner", a.learner, "the learner plugin")->required();
  train->add_option("--params", a.params, "its parameters (YAML)")->check(CLI::ExistingFile);
  handeye::tools::no_default(
      train->add_option("--set", a.sets, "a parameter KEY=VALUE (after --params)"));
  train->add_option("--data", a.data, "the samples (CSV)")->required();
  train->add_option("--inputs", a.inputs, "the input columns COL,...")->required();
  train->add_option("--outputs", a.outputs, "the output columns COL,...")->required();
  CLI::Option* order =
      train->add_option("--order", a.order, "the update order: a CSV with column idx");
  handeye::tools::no_default(
      train->add_option("--epochs", a.epochs, "epochs in a shuffled order (default 1)")
          ->check(whole(1, 1e12)))
      ->excludes(order);
  train->add_option("--seed", a.seed, "the shuffle's seed")->check(whole(0, 1e12));
  train->add_option("--save", a.save, "the model file written")->required();
  train->add_flag("--json", a.json, "one JSON line");

  CLI::App* predict =
      app.add_subcommand("predict", "predict every row of a CSV file with a saved model");
  predict->add_option("--model", a.model, "the model file")->required();
  predict->add_option("--data", a.data, "the inputs (CSV)")->required();
  predict->add_option("--out", a.out, "the CSV file written")->required();
  predict->add_option("--inputs", a.inputs,
                      "the input columns COL,..., in the model's input order");
  predict->add_option("--learner", a.learner, "the learner plugin (default: the model file's)");

  CLI::App* info = app.add_subcommand("info", "describe a saved model");
  info->add_option("MODEL", a.model, "the model file")->required();
  info->add_option("--learner", a.learner, "the learner plugin (default: the model file's)");
  info->add_flag("--json", a.json, "one JSON line");

  app.footer(kFooter);
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  a.command = handeye::tools::deepest(app)->get_name();
  return -1;
}

std::vector<std::string> search_path(const Args& a) {
  if (!a.plugin_path.empty()) return handeye::split_search_path(a.plugin_path);
  return {handeye::default_plugin_dir()};
}

// Column indices of `names` in `t`, or an error naming the missing one.
bool columns(const CsvTable& t, const std::string& file, const std::vector<std::string>& names,
             std::vector<int>& out, std::string& error) {
  out.clear();
  for (const std::string& n : names) {
    const int c = t.column(n);
    if (c < 0) {
      error = file + ": no column '" + n + "'";
      return false;
    }
    out.push_back(c);
  }
  return true;
}

int train(const Args& a) {
  auto params = handeye::load_params(a.params, a.sets, "params");
  if (!params) return fail(params.error());
  auto data = handeye::read_csv(a.data);
  if (!data) return fail(data.error());
  const CsvTable& t = data.value();
  if (t.rows.empty()) return fail(a.data + ": no rows");
  handeye::MapShape shape{split(a.inputs, ','), split(a.outputs, ',')};
  std::vector<int> in_col, out_col;
  std::string error;
  if (!columns(t, a.data, shape.inputs, in_col, error) ||
      !columns(t, a.data, shape.outputs, out_col, error)) {
    return fail(error);
  }
  // The update order: the file's, or shuffled epochs.
  std::vector<std::size_t> order;
  if (!a.order.empty()) {
    auto o = handeye::read_csv(a.order);
    if (!o) return fail(o.error());
    const int idx = o.value().column("idx");
    if (idx < 0) return fail(a.order + ": no column 'idx'");
    for (std::size_t r = 0; r < o.value().rows.size(); ++r) {
      const double v = o.value().rows[r][static_cast<std::size_t>(idx)];
      if (!(v >= 0 && v < static_cast<double>(t.rows.size())) || v != std::floor(v)) {
        return fail(a.order + ":" + std::to_string(r + 2) + ": idx " + std::to_string(v) +
                    " is not a row of " + a.data + " (0.." + std::to_string(t.rows.size() - 1) +
                    ")");
      }
      order.push_back(static_cast<std::size_t>(v));
    }
  } else {
    std::mt19937_64 rng(static_cast<std::uint64_t>(a.seed));
    std::vector<std::size_t> rows(t.rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = i;
    for (long long e = 0; e < std::max(1LL, a.epochs); ++e) {
      std::shuffle(rows.begin(), rows.end(), rng);
      order.insert(order.end(), rows.begin(), rows.end());
    }
  }
  // The data's range, for norm_in / norm_out: range.
  handeye::DataRange range;
  auto span_of = [&](const std::vector<int>& cols, std::vector<double>& lo,
                     std::vector<double>& hi) {
    lo.assign(cols.size(), INFINITY);
    hi.assign(cols.size(), -INFINITY);
    for (const auto& row : t.rows) {
      for (std::size_t j = 0; j < cols.size(); ++j) {
        lo[j] = std::min(lo[j], row[static_cast<std::size_t>(cols[j])]);
        hi[j] = std::max(hi[j], row[static_cast<std::size_t>(cols[j])]);
      }
    }
  };
  span_of(in_col, range.in_min, range.in_max);
  span_of(out_col, range.out_min, range.out_max);

  auto l = handeye::open_learner(a.learner, search_path(a), std::move(params.value()));
  if (!l) return fail(l.error());
  handeye::Learner& learner = *l.value().learner;
  if (const auto r = learner.reset(shape, &range); !r) return fail(a.learner + ": " + r.message());
  std::vector<double> x(in_col.size()), y(out_col.size());
  auto pick = [&](std::size_t row) {
    for (std::size_t j = 0; j < in_col.size(); ++j)
      x[j] = t.rows[row][static_cast<std::size_t>(in_col[j])];
    for (std::size_t j = 0; j < out_col.size(); ++j)
      y[j] = t.rows[row][static_cast<std::size_t>(out_col[j])];
  };
  for (std::size_t k = 0; k < order.size(); ++k) {
    pick(order[k]);
    if (const auto r = learner.update(x, y); !r) {
      return fail(a.data + ":" + std::to_string(order[k] + 2) + ": " + r.message());
    }
  }
  // Training error on every row of the data.
  const auto map = learner.snapshot();
  std::vector<double> yp(y.size()), se(y.size(), 0.0), mean(y.size(), 0.0), var(y.size(), 0.0);
  for (std::size_t row = 0; row < t.rows.size(); ++row) {
    pick(row);
    for (std::size_t j = 0; j < y.size(); ++j) mean[j] += y[j];
  }
  for (double& m : mean) m /= static_cast<double>(t.rows.size());
  for (std::size_t row = 0; row < t.rows.size(); ++row) {
    pick(row);
    map->predict(x.data(), yp.data(), nullptr, nullptr);
    for (std::size_t j = 0; j < y.size(); ++j) {
      se[j] += (yp[j] - y[j]) * (yp[j] - y[j]);
      var[j] += (y[j] - mean[j]) * (y[j] - mean[j]);
    }
  }
  std::vector<double> rmse(y.size()), nmse(y.size());
  for (std::size_t j = 0; j < y.size(); ++j) {
    rmse[j] = std::sqrt(se[j] / static_cast<double>(t.rows.size()));
    nmse[j] = var[j] > 0 ? se[j] / var[j] : 0.0;
  }
  if (const auto r = learner.save(a.save); !r) return fail(r.message());
  const handeye::LearnerStats s = learner.stats();
  if (a.json) {
    handeye::tools::print_json({{"learner", a.learner},
                                {"updates", order.size()},
                                {"local_models", s.local_models},
                                {"rmse", rmse},
                                {"nmse", nmse},
                                {"model", a.save}});
    return 0;
  }
  std::printf("%s: %zu updates from %zu rows, saved to %s\n", a.learner.c_str(), order.size(),
              t.rows.size(), a.save.c_str());
  std::printf("%-16s %12s %14s %14s\n", "output", "local models", "training RMSE", "training nMSE");
  for (std::size_t j = 0; j < y.size(); ++j) {
    std::printf("%-16s %12zu %14.6g %14.6g\n", shape.outputs[j].c_str(),
                j < s.local_models.size() ? s.local_models[j] : 0, rmse[j], nmse[j]);
  }
  return 0;
}

int predict(const Args& a) {
  auto l = handeye::load_model(a.model, a.learner, search_path(a));
  if (!l) return fail(l.error());
  const auto map = l.value().learner->snapshot();
  handeye::MapShape shape = map->shape();
  if (!a.inputs.empty()) {
    auto names = split(a.inputs, ',');
    if (names.size() != shape.inputs.size()) {
      return fail("--inputs: " + std::to_string(names.size()) + " columns for a model with " +
                  std::to_string(shape.inputs.size()) + " inputs");
    }
    shape.inputs = std::move(names);
  }
  auto data = handeye::read_csv(a.data);
  if (!data) return fail(data.error());
  std::vector<int> in_col;
  std::string error;
  if (!columns(data.value(), a.data, shape.inputs, in_col, error)) {
    return fail(error + " (the model's inputs are " + [&] {
      std::string s;
      for (const auto& n : shape.inputs) s += (s.empty() ? "" : ",") + n;
      return s;
    }() + ")");
  }
  std::string csv;
  for (const auto& n : shape.inputs) csv += n + ",";
  for (std::size_t j = 0; j < shape.outputs.size(); ++j) {
    csv += shape.outputs[j] + "_pred," + shape.outputs[j] + "_conf" +
           (j + 1 < shape.outputs.size() ? "," : "\n");
  }
  std::vector<double> x(in_col.size()), y(shape.outputs.size()), conf(shape.outputs.size());
  char buf[64];
  for (const auto& row : data.value().rows) {
    for (std::size_t j = 0; j < x.size(); ++j) {
      x[j] = row[static_cast<std::size_t>(in_col[j])];
      std::snprintf(buf, sizeof buf, "%.17g,", x[j]);
      csv += buf;
    }
    map->predict(x.data(), y.data(), conf.data(), nullptr);
    for (std::size_t j = 0; j < y.size(); ++j) {
      std::snprintf(buf, sizeof buf, "%.17g,%.17g%c", y[j], conf[j], j + 1 < y.size() ? ',' : '\n');
      csv += buf;
    }
  }
  if (const auto r = handeye::write_file_atomically(a.out, csv); !r) return fail(r.message());
  std::printf("%zu predictions of %s written to %s\n", data.value().rows.size(), a.model.c_str(),
              a.out.c_str());
  return 0;
}

int info(const Args& a) {
  auto l = handeye::load_model(a.model, a.learner, search_path(a));
  if (!l) return fail(l.error());
  const handeye::Learner& learner = *l.value().learner;
  const handeye::LearnerStats s = learner.stats();
  const handeye::MapShape shape = learner.shape();
  std::string models;
  for (std::size_t j = 0; j < s.local_models.size(); ++j)
    models += (j ? ", " : "") + std::to_string(s.local_models[j]);
  if (a.json) {
    handeye::tools::print_json({{"learner", l.value().plugin.name},
                                {"version", l.value().plugin.version},
                                {"inputs", shape.inputs},
                                {"outputs", shape.outputs},
                                {"samples", s.samples},
                                {"local_models", s.local_models}});
    return 0;
  }
  std::printf("model: %s\nlearner: %s %s\nsamples: %llu\nlocal models per output: [%s]\n%s",
              a.model.c_str(), l.value().plugin.name.c_str(), l.value().plugin.version.c_str(),
              static_cast<unsigned long long>(s.samples), models.c_str(),
              learner.describe().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const int rc = parse(argc, argv, a); rc >= 0) return rc;
  if (a.command == "train") return train(a);
  if (a.command == "predict") return predict(a);
  return info(a);
}
