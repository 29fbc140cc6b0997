// Close matches for a mistyped word (a subcommand, an option, a tensor name), for usage errors
// such as "unknown command 'runn'; did you mean 'run'?".
#pragma once
#include <string>
#include <vector>

namespace mmism::cli {

// The candidates nearest to `word` by edit distance (insertions, deletions, substitutions,
// adjacent swaps), nearest first, at most `limit`; only those within a third of the word's
// length (at least 1, at most 3 edits), plus candidates that contain `word` whole.
std::vector<std::string> close_matches(const std::string& word, const std::vector<std::string>& candidates,
                                       size_t limit = 3);

// "; did you mean 'a'?" / "; did you mean 'a', 'b' or 'c'?" / "" when there is none.
std::string did_you_mean(const std::vector<std::string>& matches);

}  // namespace mmism::cli
