// The ergc extension: starts `ergc lsp` for mission files. Everything else (diagnostics,
// hover, definitions, references, outline, formatting, quick fixes) is the server's.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("ergc").get("server.path") || "ergc";
  const server = { command, args: ["lsp"] };
  client = new LanguageClient(
    "ergc",
    "ergc language server",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "ergc" }, { scheme: "untitled", language: "ergc" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
