#pragma once
// Small helpers shared by the example programs: the command line (`--out DIR`, the example's own
// options, `-h` / `--help`, exit code 2 on a bad argument), printing matrices the way the seed
// prints them, and the CSV contract (DIR/<binary>_<case>.csv, header
// `k,t,u1..um,y1..yp,x1..xn[,extra...]`, 17 significant digits).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace example {

/// One CSV file an example writes: its case name (empty for the single file DIR/<name>.csv) and
/// what it holds.
struct Case {
  std::string name;  ///< the case: DIR/<name>_<case>.csv, or "" for DIR/<name>.csv
  std::string what;  ///< one line for the usage text
};

/// The examples' command line: `--name VALUE` options and bare `--name` switches, each declared
/// (with its help line) by the call that reads it, then finish(). finish() answers `-h` /
/// `--help` with the usage text on stdout (exit 0), and an unknown argument, a missing value or a
/// bad value with `<binary>: <what is wrong>` and the usage on stderr (exit 2). Values read
/// before finish() are only used after it has accepted the command line.
class Cli {
 public:
  /// \param name the example's name (the stem of its CSV files)
  /// \param about what the example does (one paragraph; the usage text wraps it)
  /// \param cases the CSV files it writes: one Case per case, or Case{"", ...} for a single file
  Cli(int argc, char** argv, std::string name, std::string about, std::vector<Case> cases)
      : args_(argv + (argc > 0 ? 1 : 0), argv + argc),
        program_(argc > 0 ? basename(argv[0]) : name),
        name_(std::move(name)),
        about_(std::move(about)),
        cases_(std::move(cases)) {}

  /// `--out DIR`: the directory the CSV files go to (default `.`); it must exist.
  std::string out_dir() {
    const std::string dir =
        value("--out", ".", "DIR", "directory the CSV files are written to; it must exist");
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) fail("--out: not a directory: " + dir);
    return dir;
  }

  /// Value of `--name VALUE`, or `fallback`.
  std::string value(const std::string& name, const std::string& fallback,
                    const std::string& metavar, const std::string& help) {
    declare(name, metavar, help + " (default: " + fallback + ")");
    for (std::size_t i = 0; i + 1 < args_.size(); ++i)
      if (args_[i] == name && !is_option(args_[i + 1])) return args_[i + 1];
    return fallback;
  }

  /// Value of `--name X`, a finite number ≥ `min`, or `fallback`.
  double number(const std::string& name, double fallback, const std::string& metavar,
                const std::string& help, double min = -std::numeric_limits<double>::infinity()) {
    std::ostringstream def;
    def << fallback;
    const std::string text = value(name, def.str(), metavar, help);
    double v = fallback;
    std::size_t used = 0;
    try {
      v = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() || !std::isfinite(v)) {
      fail(name + ": not a finite number: '" + text + "'");
      return fallback;
    }
    if (v < min) {
      std::ostringstream msg;
      msg << name << ": must be at least " << min << ", not " << text;
      fail(msg.str());
      return fallback;
    }
    return v;
  }

  /// Value of `--name N`, an integer ≥ `min`, or `fallback`.
  int integer(const std::string& name, int fallback, const std::string& metavar,
              const std::string& help, int min = std::numeric_limits<int>::min()) {
    const std::string text = value(name, std::to_string(fallback), metavar, help);
    long v = fallback;
    std::size_t used = 0;
    try {
      v = std::stol(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() || v > std::numeric_limits<int>::max() ||
        v < std::numeric_limits<int>::min()) {
      fail(name + ": not an integer: '" + text + "'");
      return fallback;
    }
    if (v < min) {
      fail(name + ": must be at least " + std::to_string(min) + ", not " + text);
      return fallback;
    }
    return int(v);
  }

  /// Value of `--name WORD`, one of `choices` (the first is the default).
  std::string choice(const std::string& name, const std::vector<std::string>& choices,
                     const std::string& help) {
    std::string metavar, list;
    for (const auto& c : choices) {
      metavar += (metavar.empty() ? "" : "|") + c;
      list += (list.empty() ? "" : " or ") + c;
    }
    const std::string v = value(name, choices.front(), metavar, help);
    for (const auto& c : choices)
      if (v == c) return v;
    fail(name + ": must be " + list + ", not '" + v + "'");
    return choices.front();
  }

  /// Whether the switch `--name` is present.
  bool flag(const std::string& name, const std::string& help) {
    declare(name, "", help);
    for (const auto& a : args_)
      if (a == name) return true;
    return false;
  }

  /// Accepts the command line (call after the last option): handles `-h` / `--help` (usage on
  /// stdout, exit 0) and rejects an unknown argument, a missing or a bad value (exit 2).
  void finish() const {
    bool help = false;
    std::string error;
    for (std::size_t i = 0; i < args_.size(); ++i) {
      const std::string& a = args_[i];
      const Option* o = find(a);
      if (a == "-h" || a == "--help") {
        help = true;
      } else if (!o) {
        if (error.empty()) error = "unknown argument: '" + a + "'";
      } else if (!o->metavar.empty()) {
        if (i + 1 < args_.size() && !is_option(args_[i + 1]))
          ++i;
        else if (error.empty())
          error = a + ": missing value " + o->metavar;
      }
    }
    if (help) {
      usage(std::cout);
      std::exit(0);
    }
    if (error.empty()) error = value_error_;
    if (!error.empty()) {
      std::cerr << program_ << ": " << error << "\n";
      usage(std::cerr);
      std::exit(2);
    }
  }

  /// The usage text: synopsis, what the example does, the CSV files, the options.
  void usage(std::ostream& os) const {
    os << "usage: " << program_;
    for (const auto& o : options_)
      os << " [" << o.name << (o.metavar.empty() ? "" : " " + o.metavar) << "]";
    os << "\n\n" << wrap(about_, 90) << "\n\n";
    if (cases_.size() == 1 && cases_.front().name.empty()) {
      os << wrap("writes DIR/" + name_ + ".csv: " + cases_.front().what, 90, "  ") << "\n";
    } else if (!cases_.empty()) {
      std::size_t w = 0;
      for (const auto& c : cases_) w = std::max(w, c.name.size());
      os << "cases (every run computes all of them; case C writes DIR/" << name_ << "_C.csv):\n";
      for (const auto& c : cases_)
        os << "  " << c.name << std::string(w + 2 - c.name.size(), ' ') << c.what << "\n";
    }
    std::vector<std::pair<std::string, std::string>> rows;
    for (const auto& o : options_)
      rows.emplace_back(o.name + (o.metavar.empty() ? "" : " " + o.metavar), o.help);
    rows.emplace_back("-h, --help", "print this help and exit");
    std::size_t w = 0;
    for (const auto& r : rows) w = std::max(w, r.first.size());
    os << "\noptions:\n";
    for (const auto& r : rows)
      os << "  " << r.first << std::string(w + 2 - r.first.size(), ' ') << r.second << "\n";
  }

 private:
  struct Option {
    std::string name, metavar, help;  // metavar empty: a switch
  };

  static std::string basename(const std::string& path) {
    const auto slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
  }
  /// `text` with its words on lines of at most `width` characters, continuation lines indented.
  static std::string wrap(const std::string& text, std::size_t width,
                          const std::string& indent = "") {
    std::istringstream words(text);
    std::string word, out;
    std::size_t line = 0;
    while (words >> word) {
      if (line > 0 && line + 1 + word.size() > width) {
        out += "\n" + indent;
        line = indent.size();
      } else if (line > 0) {
        out += " ";
        ++line;
      }
      out += word;
      line += word.size();
    }
    return out;
  }
  static bool is_option(const std::string& a) { return a.rfind("--", 0) == 0; }
  const Option* find(const std::string& name) const {
    for (const auto& o : options_)
      if (o.name == name) return &o;
    return nullptr;
  }
  void declare(const std::string& name, const std::string& metavar, const std::string& help) {
    if (!find(name)) options_.push_back({name, metavar, help});
  }
  void fail(const std::string& what) {
    if (value_error_.empty()) value_error_ = what;
  }

  std::vector<std::string> args_;
  std::string program_, name_, about_;
  std::vector<Case> cases_;
  std::vector<Option> options_;
  std::string value_error_;  // the first bad value, reported by finish()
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
