/*
 * A copy of the generated language whose parse table is dense.
 *
 * `tree-sitter generate` stores a parse state as a dense row only when it
 * has more than 64 entries (a constant of the generator); this grammar has
 * two such states of 1574. Every other state is a list of (value, symbols)
 * groups that the runtime scans linearly on each lookup: every token's
 * action, every reduction's goto, every reused node of an incremental
 * reparse. The copy made here has the same states, symbols and actions, with
 * every state as a dense row (state_count x symbol_count entries, about
 * 0.7 MB, made once per process), so a lookup is one load.
 *
 * Only the representation of the table changes: the runtime reads a state
 * below `large_state_count` from `parse_table` and never reaches the small
 * table. Iterating a state's lookaheads (`ts_lookahead_iterator`) visits the
 * symbols in id order instead of the generated groups' order; callers that
 * depend on that order use the generated language.
 */

#include "tree_sitter/parser.h"

#include <stdlib.h>
#include <string.h>

const TSLanguage *tree_sitter_modelica(void);

/* A dense copy of `tree_sitter_modelica()`, or NULL when the memory for it
 * cannot be had. The caller makes it once and keeps it for the process. */
const TSLanguage *tree_sitter_modelica_dense_build(void) {
  const TSLanguage *generated = tree_sitter_modelica();
  size_t symbols = generated->symbol_count;
  size_t states = generated->state_count;
  uint16_t *table = calloc(states * symbols, sizeof(uint16_t));
  TSLanguage *dense = malloc(sizeof(TSLanguage));
  if (!table || !dense) {
    free(table);
    free(dense);
    return NULL;
  }
  memcpy(table, generated->parse_table,
         (size_t)generated->large_state_count * symbols * sizeof(uint16_t));
  for (size_t state = generated->large_state_count; state < states; state++) {
    const uint16_t *data = &generated->small_parse_table
        [generated->small_parse_table_map[state - generated->large_state_count]];
    uint16_t *row = &table[state * symbols];
    uint16_t group_count = *data++;
    for (uint16_t group = 0; group < group_count; group++) {
      uint16_t value = *data++;
      uint16_t symbol_count = *data++;
      for (uint16_t i = 0; i < symbol_count; i++) {
        uint16_t symbol = *data++;
        /* The runtime's scan returns a symbol's first group. */
        if (symbol < symbols && row[symbol] == 0) row[symbol] = value;
      }
    }
  }
  *dense = *generated;
  dense->large_state_count = generated->state_count;
  dense->parse_table = table;
  return dense;
}
