#include "haar/data/dataset_synth.h"

#include <map>
#include <memory>
#include <mutex>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_config.h"

namespace haar {

GeneratorInfo synth_generator_info(const std::string& resolved_config_yaml, const std::string& head_obj, const Head& head) {
  GeneratorInfo g;
  g.kind = RecordKind::Synth;
  g.config_yaml = resolved_config_yaml;
  g.head_obj = head_obj;
  g.head_fingerprint = head_fingerprint(head);
  return g;
}

Dataset::SynthSource make_synth_source(const std::filesystem::path& dataset_path) {
  struct Entry {
    Head head;
    std::unique_ptr<Synthesizer> synth;
  };
  struct Cache {
    std::mutex mutex;
    std::map<std::string, std::unique_ptr<Entry>> entries;  // by config + head
  };
  auto cache = std::make_shared<Cache>();
  const std::string where = dataset_path.string();
  return [cache, where](const GeneratorInfo& g, const DatasetRecord& r) {
    const Synthesizer* synth = nullptr;
    {
      const std::lock_guard<std::mutex> lock(cache->mutex);
      auto& e = cache->entries[g.head_obj + '\n' + g.config_yaml];
      if (!e) {
        auto entry = std::make_unique<Entry>();
        HeadConfig hc;
        hc.obj = g.head_obj;
        entry->head = load_configured_head(hc);
        if (head_fingerprint(entry->head) != g.head_fingerprint)
          throw IoError(where + ": its hairstyles were synthesised on a different head than '" +
                        (g.head_obj.empty() ? std::string("the default head") : g.head_obj) + "' is now; restore that head file");
        ConfigReader root = ConfigReader::from_string(g.config_yaml, where + ":generators/config");
        entry->synth = std::make_unique<Synthesizer>(entry->head, read_synth_config(root.section("synth")));
        e = std::move(entry);
      }
      synth = e->synth.get();
    }
    if (!r.attributes) throw IoError(where + ": synthetic record " + r.source + " has no attributes (file corrupt)");
    return synth->grow(*r.attributes, r.seed, r.item);
  };
}

}  // namespace haar
