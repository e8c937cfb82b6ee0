#include "fit/pose_prior.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/ml.hpp>

#include "common/error.h"

namespace at {

int PosePrior::bestComponent(const Eigen::VectorXd& body) const {
  int best = 0;
  double lowest = std::numeric_limits<double>::max();
  for (std::size_t k = 0; k < weights.size(); ++k) {
    const double cost = 0.5 * residual(body, static_cast<int>(k)).squaredNorm() + penalties[k];
    if (cost < lowest) {
      lowest = cost;
      best = static_cast<int>(k);
    }
  }
  return best;
}

Eigen::VectorXd PosePrior::residual(const Eigen::VectorXd& body, int k) const {
  return precisionRoots[k].transpose() * (body - means[k]);
}

namespace {
void finish(PosePrior& p) {
  p.penalties.clear();
  for (std::size_t k = 0; k < p.weights.size(); ++k) {
    double logDet = 0;
    for (int i = 0; i < p.precisionRoots[k].rows(); ++i) logDet += std::log(std::abs(p.precisionRoots[k](i, i)));
    p.penalties.push_back(-std::log(std::max(p.weights[k], 1e-12)) - logDet);
  }
}
}  // namespace

PosePrior learnPosePrior(const Eigen::MatrixXd& samples, int components) {
  if (samples.cols() != PosePrior::kDims || samples.rows() < 10 * components)
    throw std::invalid_argument("the pose prior needs at least " + std::to_string(10 * components) + " samples of 69 values");
  cv::Mat data;
  cv::eigen2cv(samples, data);
  data.convertTo(data, CV_64F);
  cv::setRNGSeed(20190101);  // EM starts from k-means: the same samples give the same prior
  auto em = cv::ml::EM::create();
  em->setClustersNumber(components);
  em->setCovarianceMatrixType(cv::ml::EM::COV_MAT_GENERIC);
  em->setTermCriteria(cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-6));
  if (!em->trainEM(data)) throw std::runtime_error("EM did not converge on the pose samples");
  PosePrior p;
  cv::Mat w = em->getWeights(), means = em->getMeans();
  std::vector<cv::Mat> covs;
  em->getCovs(covs);
  for (int k = 0; k < components; ++k) {
    p.weights.push_back(w.at<double>(0, k));
    Eigen::MatrixXd mu, cov;
    cv::cv2eigen(means.row(k), mu);
    cv::cv2eigen(covs[k], cov);
    p.means.push_back(mu.transpose());
    // A floor on the variances keeps rarely seen directions from becoming walls.
    cov += 1e-3 * Eigen::MatrixXd::Identity(cov.rows(), cov.cols());
    const Eigen::MatrixXd precision = cov.inverse();
    p.precisionRoots.push_back(Eigen::LLT<Eigen::MatrixXd>(precision).matrixL());
  }
  finish(p);
  return p;
}

void savePosePrior(const PosePrior& p, const std::string& path) {
  nlohmann::json doc;
  doc["format"] = "actiontransfer.pose-prior";
  doc["version"] = 1;
  doc["dimensions"] = PosePrior::kDims;
  for (std::size_t k = 0; k < p.weights.size(); ++k) {
    nlohmann::json c;
    c["weight"] = p.weights[k];
    c["mean"] = std::vector<double>(p.means[k].data(), p.means[k].data() + p.means[k].size());
    std::vector<double> l;
    for (int i = 0; i < p.precisionRoots[k].rows(); ++i)
      for (int j = 0; j <= i; ++j) l.push_back(p.precisionRoots[k](i, j));
    c["precision_cholesky_lower"] = l;
    doc["components"].push_back(c);
  }
  std::ofstream out(path);
  if (!(out << doc.dump())) throw InputError(path, 0, "cannot write the file");
}

PosePrior loadPosePrior(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open the pose prior");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("invalid JSON: ") + e.what());
  }
  const int d = PosePrior::kDims;
  PosePrior p;
  try {
    if (doc.at("dimensions").get<int>() != d) throw InputError(path, 0, "the prior is not over 69 rotation values");
    for (const auto& c : doc.at("components")) {
      const auto mean = c.at("mean").get<std::vector<double>>();
      const auto l = c.at("precision_cholesky_lower").get<std::vector<double>>();
      if (static_cast<int>(mean.size()) != d || static_cast<int>(l.size()) != d * (d + 1) / 2)
        throw InputError(path, 0, "a component has the wrong size");
      p.weights.push_back(c.at("weight").get<double>());
      p.means.push_back(Eigen::Map<const Eigen::VectorXd>(mean.data(), d));
      Eigen::MatrixXd lm = Eigen::MatrixXd::Zero(d, d);
      std::size_t n = 0;
      for (int i = 0; i < d; ++i)
        for (int j = 0; j <= i; ++j) lm(i, j) = l[n++];
      p.precisionRoots.push_back(lm);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("not a pose prior: ") + e.what());
  }
  if (p.weights.empty()) throw InputError(path, 0, "the prior has no components");
  finish(p);
  return p;
}

}  // namespace at
