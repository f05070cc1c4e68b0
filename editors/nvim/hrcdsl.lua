-- hrcdsl language server for Neovim >= 0.10 (built-in client, no plugins).
-- Put this file in ~/.config/nvim/plugin/ (or require it from init.lua).
vim.filetype.add({ extension = { hrc = "hrc" } })

vim.api.nvim_create_autocmd("FileType", {
  pattern = "hrc",
  callback = function(args)
    vim.bo[args.buf].commentstring = "% %s"
    vim.lsp.start({
      name = "hrcdsl",
      cmd = { "hrcdsl", "lsp" }, -- or { "/path/to/.venv/bin/hrcdsl", "lsp" }
      root_dir = vim.fs.root(args.buf, { ".git", "pyproject.toml" }) or vim.fn.getcwd(),
    })
  end,
})
