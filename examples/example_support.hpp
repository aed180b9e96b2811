#pragma once
// Small helpers shared by the example programs: command-line flags, printing matrices the way
// the seed prints them, and the CSV contract (`--out DIR`, DIR/<binary>_<case>.csv, header
// `k,t,u1..um,y1..yp,x1..xn[,extra...]`, 17 significant digits).

#include <Eigen/Core>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace example {

/// Command-line flags: `--name value` options and bare `--name` switches.
class Cli {
 public:
  Cli(int argc, char** argv) : args_(argv + 1, argv + argc) {}

  /// Value of `--name VALUE`, or `fallback`.
  std::string value(const std::string& name, const std::string& fallback) {
    known_.insert(name);
    for (std::size_t i = 0; i + 1 < args_.size(); ++i)
      if (args_[i] == name) return args_[i + 1];
    return fallback;
  }
  double number(const std::string& name, double fallback) {
    return std::stod(value(name, std::to_string(fallback)));
  }
  /// Whether the switch `--name` is present.
  bool flag(const std::string& name) {
    known_.insert(name);
    for (const auto& a : args_)
      if (a == name) return true;
    return false;
  }
  /// Rejects any argument not asked for (call after the last value/flag).
  void finish() const {
    for (std::size_t i = 0; i < args_.size(); ++i) {
      const bool opt = known_.count(args_[i]) > 0;
      const bool val = i > 0 && known_.count(args_[i - 1]) > 0 && args_[i - 1].rfind("--", 0) == 0;
      if (!opt && !val) throw std::invalid_argument("unknown argument: " + args_[i]);
    }
  }

 private:
  std::vector<std::string> args_;
  std::set<std::string> known_;
};

/// Prints a matrix under a name, like MATLAB's display.
template <typename Derived>
void print(const std::string& name, const Eigen::MatrixBase<Derived>& M, int precision = 4) {
  const Eigen::IOFormat fmt(precision, 0, "  ", "\n", "    ", "");
  std::cout << name << " =\n" << M.format(fmt) << "\n";
}

/// CSV time series in the examples' contract.
class Csv {
 public:
  /// Opens DIR/<stem>.csv and writes the header k,t,u1..um,y1..yp,x1..xn followed by `extra`.
  Csv(const std::string& dir, const std::string& stem, int m, int p, int n,
      const std::vector<std::string>& extra = {})
      : path_(dir + "/" + stem + ".csv"), file_(path_) {
    if (!file_) throw std::runtime_error("cannot write " + path_);
    file_ << "k,t";
    for (int i = 1; i <= m; ++i) file_ << ",u" << i;
    for (int i = 1; i <= p; ++i) file_ << ",y" << i;
    for (int i = 1; i <= n; ++i) file_ << ",x" << i;
    for (const auto& e : extra) file_ << "," << e;
    file_ << "\n" << std::setprecision(17);
  }
  /// One row: step k, time t, input u, output y, state x, then the extra columns.
  template <typename DU, typename DY, typename DX>
  void row(long k, double t, const Eigen::MatrixBase<DU>& u, const Eigen::MatrixBase<DY>& y,
           const Eigen::MatrixBase<DX>& x, const std::vector<double>& extra = {}) {
    file_ << k << "," << t;
    for (Eigen::Index i = 0; i < u.size(); ++i) file_ << "," << double(u(i));
    for (Eigen::Index i = 0; i < y.size(); ++i) file_ << "," << double(y(i));
    for (Eigen::Index i = 0; i < x.size(); ++i) file_ << "," << double(x(i));
    for (double e : extra) file_ << "," << e;
    file_ << "\n";
  }
  const std::string& path() const { return path_; }
  ~Csv() { std::cout << "wrote " << path_ << "\n"; }

 private:
  std::string path_;
  std::ofstream file_;
};

/// Fails the example (exit code 1) with a message when a printed number is not what the
/// seed (or an independent computation) says.
inline void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::cerr << "CHECK FAILED: " << what << "\n";
    std::exit(1);
  }
}

}  // namespace example
