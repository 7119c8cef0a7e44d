#pragma once
/// Pieces of WriteReplay (include/caravan/io/replay.hpp) shared by src/io/replay*.cpp: the run
/// folder's CSV files read column by column, the downsampling of the trajectory for the page, and
/// the static Fig. 5 plot. Not installed.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace caravan::replay_detail {

/// A CSV file with a header row, held column by column. Cells that are empty, "nan" or not a
/// number read as NaN; a column in which some cell is text that is not a number also keeps the text.
struct CsvTable {
  std::vector<std::string> names;               ///< header, one per column
  std::vector<std::vector<double>> values;      ///< values[c][row]
  std::vector<std::vector<std::string>> text;   ///< text[c][row] for text columns, else empty
  std::size_t rows = 0;

  /// Index of the column `name`, -1 when absent.
  int Find(std::string_view name) const;
  /// The column `name`, nullptr when absent.
  const std::vector<double>* Column(std::string_view name) const;
};

/// Reads a CSV file, keeping only the columns for which keep(name) is true (all when keep is
/// null). A last line cut short (an interrupted run) is dropped; any other malformed line is an
/// error. Returns an empty string on success, else a message naming the file and the line.
std::string ReadCsv(const std::string& path, bool (*keep)(std::string_view name), CsvTable& out);

/// Rows of the trajectory to embed: about `rate_hz` rows per second, plus the first and last
/// rows, both rows around every change of a contact flag or of a disturbance switching on or off
/// (so that the page finds liftoff and touchdown exactly), and the rows around each event time.
std::vector<std::size_t> DownsampleRows(const CsvTable& trajectory, double rate_hz,
                                        const std::vector<double>& event_times);

/// One curve of the static plot.
struct SvgSeries {
  std::string label;
  std::string color;  ///< CSS colour
  std::vector<double> t, y;
};

/// One panel: a title with its unit and its curves against time.
struct SvgPanel {
  std::string title;
  std::string unit;
  std::vector<SvgSeries> series;
};

/// A time interval shaded in every panel (a disturbance), or a vertical line (t0 == t1, a failure).
struct SvgMark {
  double t0 = 0.0, t1 = 0.0;
  std::string label;
  std::string color;
};

/// The Fig. 5 plot as a standalone SVG document: panels stacked over a shared time axis [t0, t1].
std::string FigureSvg(const std::string& title, const std::vector<SvgPanel>& panels, double t0, double t1,
                      const std::vector<SvgMark>& marks);

/// Escapes &, <, >, " and ' for XML text and attributes.
std::string XmlEscape(std::string_view s);

/// Colours shared with the page (viewer/src/scene.js).
inline constexpr std::string_view kPayloadColor = "#2ca02c";
std::string RobotColor(std::size_t robot_index);

}  // namespace caravan::replay_detail
