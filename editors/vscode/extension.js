// Minimal VS Code client for the hrcdsl language server: starts `hrcdsl lsp` on stdio.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace
    .getConfiguration("hrcdsl")
    .get("server.command", ["hrcdsl", "lsp"]);
  client = new LanguageClient(
    "hrcdsl",
    "hrcdsl language server",
    { command, args },
    {
      documentSelector: [
        { scheme: "file", language: "hrc" },
        { scheme: "untitled", language: "hrc" },
      ],
    }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
