#include "logger/record_ledger.h"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lcmtypes/lcm_validate.h"
#include "logger/csv_writer.h"
#include "logger/event_log.h"
#include "logger/run_filter.h"

namespace bdrl::logger {
namespace {

bool ParseInt(const std::string& text, int64_t* out) {
  if (text.empty()) return false;
  size_t used = 0;
  try {
    *out = std::stoll(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size();
}

int Column(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  return it == header.end() ? -1 : static_cast<int>(it - header.begin());
}

}  // namespace

RecordId IdOf(const episode_summary_t& e) { return {e.timeline, e.record, e.timeline_start}; }
RecordId IdOf(const evaluation_result_t& r) { return {r.timeline, r.record, r.timeline_start}; }

bool RecordTimelines::Learn(const RecordId& id) {
  if (id.timeline <= 0 || id.record < 0 || id.timeline_start < 0 || id.timeline_start > id.record) {
    return false;
  }
  const auto it = starts_.find(id.timeline);
  if (it != starts_.end()) return it->second == id.timeline_start;
  if (starts_.size() >= kMaxTimelines) return false;
  starts_.emplace(id.timeline, id.timeline_start);
  return true;
}

int64_t RecordTimelines::Owner(int64_t record) const {
  for (auto it = starts_.rbegin(); it != starts_.rend(); ++it) {
    if (it->second <= record) return it->first;
  }
  return 0;
}

std::vector<RecordEntry> RecordsOfRows(const std::vector<std::string>& header,
                                       const std::vector<std::vector<std::string>>& rows,
                                       bool evaluation_results) {
  const int record = Column(header, "record"), timeline = Column(header, "timeline"),
            start = Column(header, "timeline_start"), evaluation = Column(header, "evaluation"),
            episode = Column(header, "episode");
  std::vector<RecordEntry> entries;
  if (record < 0 || timeline < 0 || start < 0) return entries;
  const int needed = std::max({record, timeline, start, evaluation, episode});
  for (const auto& row : rows) {
    if (static_cast<int>(row.size()) <= needed) continue;
    RecordEntry e;
    e.evaluation_result = evaluation_results;
    if (!ParseInt(row[static_cast<size_t>(record)], &e.id.record) ||
        !ParseInt(row[static_cast<size_t>(timeline)], &e.id.timeline) ||
        !ParseInt(row[static_cast<size_t>(start)], &e.id.timeline_start) || !e.id.numbered()) {
      continue;
    }
    if (episode >= 0) ParseInt(row[static_cast<size_t>(episode)], &e.episode);
    e.evaluation = evaluation >= 0 && row[static_cast<size_t>(evaluation)] == "1";
    entries.push_back(e);
  }
  return entries;
}

std::vector<RecordEntry> ReadCsvRecords(const std::string& path, bool evaluation_results) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::stringstream text;
  text << in.rdbuf();
  std::vector<CsvRow> rows = ParseCsv(text.str());
  if (rows.empty()) return {};
  const CsvRow header = rows.front();
  rows.erase(rows.begin());
  return RecordsOfRows(header, rows, evaluation_results);
}

std::vector<RecordEntry> ReadLogRecords(const std::string& log_base, const std::string& run_id) {
  std::vector<RecordEntry> entries;
  const auto wanted = [](const std::string& channel) {
    return channel == kEpisodeChannel || channel == kEvalChannel;
  };
  for (const std::string& path : ListRotatedLogs(log_base)) {
    EventLogReader reader(path);
    while (auto event = reader.NextOn(wanted)) {
      RecordEntry e;
      if (event->channel == kEpisodeChannel) {
        episode_summary_t s;
        if (!DecodeLcm(event->data.data(), event->data.size(), &s).ok()) continue;
        if (!run_id.empty() && s.run_id != run_id) continue;
        e.id = IdOf(s);
        e.evaluation = s.evaluation;
        e.episode = s.episode;
      } else {
        evaluation_result_t r;
        if (!DecodeLcm(event->data.data(), event->data.size(), &r).ok()) continue;
        if (!run_id.empty() && r.run_id != run_id) continue;
        e.id = IdOf(r);
        e.evaluation_result = true;
        e.episode = r.episode;
      }
      if (e.id.numbered()) entries.push_back(e);
    }
  }
  return entries;
}

std::optional<RecordExpectation> ReadRecordExpectation(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    RecordExpectation e;
    e.records = j.at("records").get<int64_t>();
    e.first_episode = j.at("first_episode").get<int64_t>();
    e.episodes = j.at("episodes").get<int64_t>();
    if (e.records < 0 || e.first_episode < 0 || e.episodes < e.first_episode) return std::nullopt;
    return e;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string DescribeRanges(const std::vector<int64_t>& sorted, int64_t total) {
  std::string text;
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    while (j + 1 < sorted.size() && sorted[j + 1] == sorted[j] + 1) ++j;
    if (!text.empty()) text += ", ";
    text += std::to_string(sorted[i]);
    if (j > i) text += "-" + std::to_string(sorted[j]);
    i = j + 1;
  }
  if (total > static_cast<int64_t>(sorted.size())) text += ", ...";
  return text;
}

bool RecordAudit::ok() const {
  const auto sink_ok = [this](const Sink& s) {
    return s.live == expected.records && s.missing_count == 0 && s.duplicates == 0 && s.beyond == 0;
  };
  return sink_ok(csv) && sink_ok(log) && missing_episode_count == 0 && duplicate_episodes == 0;
}

std::string RecordAudit::Describe() const {
  if (ok()) return "";
  std::vector<std::string> parts;
  const int64_t want_episodes = std::max<int64_t>(0, expected.episodes - expected.first_episode);
  if (missing_episode_count > 0 || duplicate_episodes > 0) {
    std::string p = "episodes.csv holds " + std::to_string(training_present) + " of the " +
                    std::to_string(want_episodes) + " training episodes";
    if (missing_episode_count > 0) {
      p += " (missing " + DescribeRanges(missing_episodes, missing_episode_count) + ")";
    }
    if (duplicate_episodes > 0) {
      p += ", " + std::to_string(duplicate_episodes) + " unmarked duplicate rows";
    }
    parts.push_back(p);
  }
  for (const Sink* s : {&csv, &log}) {
    if (s->live == expected.records && s->missing_count == 0 && s->duplicates == 0 &&
        s->beyond == 0) {
      continue;
    }
    std::string p = s->name + " holds " + std::to_string(s->live) + " of " +
                    std::to_string(expected.records) + " records";
    if (s->missing_count > 0) {
      p += " (missing records " + DescribeRanges(s->missing, s->missing_count) + ")";
    }
    if (s->duplicates > 0) p += ", " + std::to_string(s->duplicates) + " duplicates";
    if (s->beyond > 0) p += ", " + std::to_string(s->beyond) + " records the agent did not count";
    parts.push_back(p);
  }
  std::string text;
  for (const auto& p : parts) text += (text.empty() ? "" : "; ") + p;
  return text;
}

RecordAudit AuditRunRecords(const std::string& run_dir, const std::string& run_id,
                            const RecordExpectation& expected) {
  RecordAudit audit;
  audit.expected = expected;
  audit.csv.name = "episodes.csv + evaluation.csv";
  audit.log.name = "log.lcmlog";
  std::vector<RecordEntry> csv = ReadCsvRecords(run_dir + "/episodes.csv", false);
  for (const RecordEntry& e : ReadCsvRecords(run_dir + "/evaluation.csv", true)) csv.push_back(e);
  const std::vector<RecordEntry> abandoned_episodes =
      ReadCsvRecords(run_dir + "/abandoned_episodes.csv", false);
  const std::vector<RecordEntry> abandoned_evaluation =
      ReadCsvRecords(run_dir + "/abandoned_evaluation.csv", true);
  audit.abandoned = static_cast<int64_t>(abandoned_episodes.size() + abandoned_evaluation.size());
  const std::vector<RecordEntry> log = ReadLogRecords(run_dir + "/log.lcmlog", run_id);

  // The timelines as every record of the folder shows them (a CSV row dropped for a resume was
  // moved to an abandoned_*.csv file, and the log keeps every timeline's records).
  RecordTimelines timelines;
  const std::vector<RecordEntry>* lists[] = {&csv, &abandoned_episodes, &abandoned_evaluation,
                                             &log};
  for (const std::vector<RecordEntry>* list : lists) {
    for (const RecordEntry& e : *list) timelines.Learn(e.id);
  }
  const auto count = [&](const std::vector<RecordEntry>& entries, RecordAudit::Sink* sink) {
    std::map<int64_t, int64_t> copies;
    for (const RecordEntry& e : entries) {
      if (timelines.Live(e.id)) ++copies[e.id.record];
    }
    for (const auto& [record, n] : copies) {
      if (record >= expected.records) {
        ++sink->beyond;
      } else {
        ++sink->live;
      }
      sink->duplicates += n - 1;
    }
    for (int64_t r = 0; r < expected.records; ++r) {
      if (copies.count(r) != 0) continue;
      ++sink->missing_count;
      if (sink->missing.size() < RecordAudit::kMaxListed) sink->missing.push_back(r);
    }
  };
  count(csv, &audit.csv);
  count(log, &audit.log);

  std::map<int64_t, int64_t> episodes;  // live training rows per episode index
  for (const RecordEntry& e : csv) {
    if (!e.evaluation_result && !e.evaluation && timelines.Live(e.id)) ++episodes[e.episode];
  }
  for (int64_t k = expected.first_episode; k < expected.episodes; ++k) {
    const auto it = episodes.find(k);
    if (it == episodes.end()) {
      ++audit.missing_episode_count;
      if (audit.missing_episodes.size() < RecordAudit::kMaxListed) {
        audit.missing_episodes.push_back(k);
      }
      continue;
    }
    ++audit.training_present;
    audit.duplicate_episodes += it->second - 1;
  }
  return audit;
}

}  // namespace bdrl::logger
