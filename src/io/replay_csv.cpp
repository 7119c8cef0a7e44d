// Reading the run folder's CSV files column by column, and choosing the trajectory rows that the
// replay page embeds.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "replay_internal.hpp"

namespace caravan::replay_detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Splits one line at commas; a field in double quotes may hold commas ("" is a quote).
void SplitLine(std::string_view line, std::vector<std::string>& fields) {
  fields.clear();
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back(Trim(field));
      field.clear();
    } else {
      field += c;
    }
  }
  fields.emplace_back(Trim(field));
}

// A number, or NaN for "", "nan", "-nan", "NaN"; false when the cell is text.
bool ParseCell(std::string_view s, double& value) {
  if (s.empty()) {
    value = kNaN;
    return true;
  }
  const char* first = s.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, s.data() + s.size(), value);
  if (ec == std::errc::result_out_of_range) {
    value = (*first == '-') ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
    return true;
  }
  if (ec != std::errc() || ptr != s.data() + s.size()) {
    value = kNaN;
    return false;
  }
  return true;
}

}  // namespace

int CsvTable::Find(std::string_view name) const {
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c] == name) return static_cast<int>(c);
  }
  return -1;
}

const std::vector<double>* CsvTable::Column(std::string_view name) const {
  const int c = Find(name);
  return c < 0 ? nullptr : &values[static_cast<std::size_t>(c)];
}

std::string ReadCsv(const std::string& path, bool (*keep)(std::string_view name), CsvTable& out) {
  out = CsvTable{};
  std::ifstream in(path, std::ios::binary);
  if (!in) return path + ": cannot open";
  std::string line;
  if (!std::getline(in, line) || Trim(line).empty()) return path + ": no header row";
  std::vector<std::string> fields;
  SplitLine(line, fields);
  std::vector<int> slot(fields.size(), -1);  // file column -> kept column
  for (std::size_t c = 0; c < fields.size(); ++c) {
    if (fields[c].empty()) return path + ": header column " + std::to_string(c + 1) + " has no name";
    if (keep != nullptr && !keep(fields[c])) continue;
    slot[c] = static_cast<int>(out.names.size());
    out.names.push_back(fields[c]);
  }
  out.values.resize(out.names.size());
  out.text.resize(out.names.size());
  const std::size_t width = fields.size();

  std::vector<std::string> pending;  // a short line is an error only if more lines follow
  std::size_t pending_line = 0;
  std::size_t line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (Trim(line).empty()) continue;
    if (!pending.empty()) {
      std::ostringstream os;
      os << path << ": line " << pending_line << " has " << pending.size() << " fields, the header has " << width;
      return os.str();
    }
    SplitLine(line, fields);
    if (fields.size() != width) {
      if (fields.size() < width) {
        pending = fields;
        pending_line = line_number;
        continue;
      }
      std::ostringstream os;
      os << path << ": line " << line_number << " has " << fields.size() << " fields, the header has " << width;
      return os.str();
    }
    for (std::size_t c = 0; c < width; ++c) {
      if (slot[c] < 0) continue;
      const auto k = static_cast<std::size_t>(slot[c]);
      double v = kNaN;
      const bool numeric = ParseCell(fields[c], v);
      auto& text = out.text[k];
      if (!numeric && text.empty()) {
        // The first text cell: keep the text of this column from here on, back-filling earlier rows.
        text.reserve(out.rows + 1);
        for (std::size_t r = 0; r < out.rows; ++r) {
          const double prev = out.values[k][r];
          std::ostringstream os;
          if (std::isfinite(prev)) os << prev;
          text.push_back(os.str());
        }
      }
      if (!text.empty() || !numeric) text.push_back(fields[c]);
      out.values[k].push_back(v);
    }
    ++out.rows;
  }
  if (in.bad()) return path + ": read error";
  return "";
}

std::vector<std::size_t> DownsampleRows(const CsvTable& trajectory, double rate_hz,
                                        const std::vector<double>& event_times) {
  const std::size_t n = trajectory.rows;
  std::vector<std::size_t> rows;
  if (n == 0) return rows;
  const std::vector<double>* t = trajectory.Column("t");
  std::vector<char> keep(n, 0);
  keep[0] = keep[n - 1] = 1;

  // The plant step: the median of the time steps (robust to a repeated or missing row).
  std::size_t stride = 1;
  if (t != nullptr && n > 2 && rate_hz > 0.0) {
    std::vector<double> steps;
    steps.reserve(n - 1);
    for (std::size_t k = 1; k < n; ++k) {
      const double d = (*t)[k] - (*t)[k - 1];
      if (std::isfinite(d) && d > 0.0) steps.push_back(d);
    }
    if (!steps.empty()) {
      std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
      const double dt = steps[steps.size() / 2];
      stride = std::max<std::size_t>(1, static_cast<std::size_t>(std::floor(1.0 / (rate_hz * dt) + 0.5)));
    }
  }
  for (std::size_t k = 0; k < n; k += stride) keep[k] = 1;

  // Both rows around a switch of a contact flag, or of a disturbance turning on or off.
  auto ends_with = [](const std::string& s, std::string_view suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  for (std::size_t c = 0; c < trajectory.names.size(); ++c) {
    const std::string& name = trajectory.names[c];
    const bool contact = ends_with(name, ".contact");
    const bool disturbance = name.find(".disturbance.") != std::string::npos;
    if (!contact && !disturbance) continue;
    const auto& v = trajectory.values[c];
    auto state = [&](std::size_t k) { return contact ? v[k] > 0.5 : (std::isfinite(v[k]) && v[k] != 0.0); };
    for (std::size_t k = 1; k < n; ++k) {
      if (state(k) != state(k - 1)) keep[k - 1] = keep[k] = 1;
    }
  }
  if (t != nullptr) {
    for (const double te : event_times) {
      if (!std::isfinite(te)) continue;
      const auto it = std::lower_bound(t->begin(), t->end(), te);
      const auto k = static_cast<std::size_t>(std::min<std::ptrdiff_t>(it - t->begin(), static_cast<std::ptrdiff_t>(n - 1)));
      keep[k] = 1;
      if (k > 0) keep[k - 1] = 1;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (keep[k]) rows.push_back(k);
  }
  return rows;
}

}  // namespace caravan::replay_detail
