-- Headless Neovim check of the Modelica queries (Neovim 0.7 and later).
--
--   nvim --headless -u NONE -l test/nvim-check.lua          (Neovim >= 0.9)
--   nvim --headless -u NONE -c 'luafile test/nvim-check.lua' (Neovim 0.7, 0.8)
--
-- Environment:
--   MODELICA_PARSER  shared library of the parser. Neovim 0.7 and 0.8 load
--                    language ABI 13-14 only: build it from a scratch copy,
--                    `tree-sitter generate --abi 14` there, then
--                    `cc -O2 -shared -fPIC -Isrc src/parser.c -o modelica.so`.
--   MODELICA_QUERIES directory of highlights/locals/folds/indents.scm
--                    (default: queries/ next to this script's test/ dir).
--   MODELICA_FILES   whitespace-separated .mo files to exercise (optional).
--   MODELICA_FILE_LIST  a file naming further .mo files, one a line.
--   MODELICA_MISSES  how many indentation differences to list per file (5).
--
-- It compiles the four queries with Neovim's own query parser, attaches the
-- built-in highlighter to each file, runs every query over it (predicates
-- such as `any-of?` included), and re-computes the indentation of every
-- line with the algorithm of nvim-treesitter's indent module (the one that
-- reads `@indent.begin`/`@indent.branch`/...), comparing it with the
-- file's own indentation. Exits non-zero when a query fails to load or run.

local ts = vim.treesitter
local lang = 'modelica'

local function out(msg)
  io.stdout:write(msg .. '\n')
end

local failures = 0
local function fail(msg)
  failures = failures + 1
  out('FAIL ' .. msg)
end

local function finish()
  out(failures == 0 and 'OK' or (failures .. ' failure(s)'))
  vim.cmd((failures == 0 and 'qa!' or 'cq!'))
end

local script = debug.getinfo(1, 'S').source:sub(2)
local grammar_dir = vim.fn.fnamemodify(script, ':p:h:h')
local queries_dir = os.getenv('MODELICA_QUERIES') or (grammar_dir .. '/queries')
local parser_path = os.getenv('MODELICA_PARSER')

-- ── Load the language ─────────────────────────────────────────────────────
if not parser_path then
  fail('set MODELICA_PARSER to the compiled parser')
  return finish()
end
local ok, err
if ts.language and ts.language.add then
  ok, err = pcall(ts.language.add, lang, { path = parser_path })
else
  ok, err = pcall(ts.require_language, lang, parser_path)
end
if not ok then
  fail('loading ' .. parser_path .. ': ' .. tostring(err))
  return finish()
end
out('loaded ' .. parser_path)

-- ── Compile the queries ───────────────────────────────────────────────────
local parse_query = (ts.query and ts.query.parse) or ts.parse_query
local set_query = (ts.query and ts.query.set) or ts.set_query
local queries = {}
for _, name in ipairs({ 'highlights', 'locals', 'folds', 'indents' }) do
  local path = queries_dir .. '/' .. name .. '.scm'
  local text = table.concat(vim.fn.readfile(path), '\n')
  local qok, q = pcall(parse_query, lang, text)
  if qok then
    queries[name] = q
    set_query(lang, name, text)
    out(string.format('query %-10s ok (%d captures)', name, #q.captures))
  else
    fail('query ' .. name .. ': ' .. tostring(q))
  end
end

-- ── Indentation, after nvim-treesitter's lua/nvim-treesitter/indent.lua ───
-- (`@indent.align` is not used by the Modelica queries and is left out.)
local function indent_map(q, root, bufnr)
  local map = {}
  for _, c in ipairs(q.captures) do
    map[c] = {}
  end
  for id, node, metadata in q:iter_captures(root, bufnr, 0, -1) do
    map[q.captures[id]][node:id()] = metadata or {}
  end
  setmetatable(map, {
    __index = function()
      return {}
    end,
  })
  return map
end

local function get_indent(bufnr, root, map, lnum, sw)
  local line = vim.api.nvim_buf_get_lines(bufnr, lnum - 1, lnum, false)[1]
  local col = #line:match('^%s*')
  local node = root:descendant_for_range(lnum - 1, col, lnum - 1, col + 1)
  if map['indent.zero'][node:id()] then
    return 0
  end
  local indent = 0
  local processed = {}
  while node do
    local id = node:id()
    local srow, _, erow = node:range()
    if
      not map['indent.begin'][id]
      and map['indent.auto'][id]
      and srow < lnum - 1
      and lnum - 1 <= erow
    then
      return -1
    end
    if
      not map['indent.begin'][id]
      and map['indent.ignore'][id]
      and srow < lnum - 1
      and lnum - 1 <= erow
    then
      return 0
    end
    local done = false
    if
      not processed[srow]
      and (
        (map['indent.branch'][id] and srow == lnum - 1)
        or (map['indent.dedent'][id] and srow ~= lnum - 1)
      )
    then
      indent = indent - sw
      done = true
    end
    local should = not processed[srow]
    local in_err = false
    if should then
      local parent = node:parent()
      in_err = parent and parent:has_error() or false
    end
    local begin = map['indent.begin'][id]
    if
      should
      and begin
      and (srow ~= erow or in_err or begin['indent.immediate'])
      and (srow ~= lnum - 1 or begin['indent.start_at_same_line'])
    then
      indent = indent + sw
      done = true
    end
    processed[srow] = processed[srow] or done
    node = node:parent()
  end
  return indent
end

-- ── Exercise the files ────────────────────────────────────────────────────
local max_misses = tonumber(os.getenv('MODELICA_MISSES') or '5')
local files = vim.split(os.getenv('MODELICA_FILES') or '', '%s+', { trimempty = true })
if os.getenv('MODELICA_FILE_LIST') then
  vim.list_extend(files, vim.fn.readfile(os.getenv('MODELICA_FILE_LIST')))
end
local total_lines, same_indent, total_ann, same_ann = 0, 0, 0, 0
for _, file in ipairs(files) do
  vim.cmd('silent edit ' .. vim.fn.fnameescape(file))
  local bufnr = vim.api.nvim_get_current_buf()
  local pok, parser = pcall(ts.get_parser, bufnr, lang)
  if not pok then
    fail(file .. ': ' .. tostring(parser))
  else
    local root = parser:parse()[1]:root()
    local hok, herr = pcall(ts.highlighter.new, parser)
    if not hok then
      fail(file .. ': highlighter: ' .. tostring(herr))
    end
    local counts = {}
    for name, q in pairs(queries) do
      local rok, rerr = pcall(function()
        local n = 0
        for id in q:iter_captures(root, bufnr, 0, -1) do
          n = n + 1
          if name == 'highlights' then
            local c = q.captures[id]
            counts[c] = (counts[c] or 0) + 1
          end
        end
        return n
      end)
      if not rok then
        fail(file .. ': running ' .. name .. ': ' .. tostring(rerr))
      end
    end
    if queries.indents then
      -- Some MSL files are shifted as a whole, or in parts: compare the
      -- change of indentation from the previous line, computed and in the
      -- file. Lines inside annotations (laid out by graphical editors) are
      -- counted apart.
      local map = indent_map(queries.indents, root, bufnr)
      local n, same, an, asame, misses = 0, 0, 0, 0, {}
      local prev_want, prev_have
      for lnum = 1, vim.api.nvim_buf_line_count(bufnr) do
        local text = vim.api.nvim_buf_get_lines(bufnr, lnum - 1, lnum, false)[1]
        if not text:match('^%s*$') then
          local want = get_indent(bufnr, root, map, lnum, 2)
          local have = #text:match('^%s*')
          if want >= 0 and prev_want then
            local first = root:descendant_for_range(lnum - 1, have, lnum - 1, have + 1)
            local in_annotation = false
            local up = first
            while up do
              if up:type() == 'annotation_clause' and up:start() < lnum - 1 then
                in_annotation = true
                break
              end
              up = up:parent()
            end
            local agrees = want - prev_want == have - prev_have
            if in_annotation then
              an = an + 1
              asame = asame + (agrees and 1 or 0)
            else
              n = n + 1
              if agrees then
                same = same + 1
              elseif #misses < max_misses then
                table.insert(misses, string.format('%d: step %+d, file %+d (%s in %s)',
                  lnum, want - prev_want, have - prev_have, first:type(),
                  first:parent() and first:parent():type() or '-'))
              end
            end
          end
          if want >= 0 then
            prev_want, prev_have = want, have
          else
            -- inside a multi-line string or comment: keep the file's indent
            prev_want, prev_have = nil, nil
          end
        end
      end
      total_lines, same_indent = total_lines + n, same_indent + same
      total_ann, same_ann = total_ann + an, same_ann + asame
      out(string.format('%s: root %s, error %s; indentation steps as in the file: %d/%d lines, '
        .. 'in annotations %d/%d', file, root:type(), tostring(root:has_error()), same, n,
        asame, an))
      for _, m in ipairs(misses) do
        out('    ' .. m)
      end
    end
    local names = vim.tbl_keys(counts)
    table.sort(names)
    local parts = {}
    for _, c in ipairs(names) do
      table.insert(parts, c .. '=' .. counts[c])
    end
    out('    captures: ' .. table.concat(parts, ' '))
  end
end
if total_lines > 0 then
  out(string.format('indentation agrees with the files on %d of %d lines (%.1f%%) outside '
    .. 'annotations, on %d of %d inside', same_indent, total_lines,
    100 * same_indent / total_lines, same_ann, total_ann))
end
finish()
