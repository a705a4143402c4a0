"""A minimal OpenAI-compatible chat server over the embedded SmolLM2-135M (benchmark helper).

    .venv/bin/python benchmarks/reader/local_chat_server.py --port 8765 &
    olaf critic-eval ... --critic openai --option base_url=http://127.0.0.1:8765/v1 --option model=smollm2

It lets the ``openai`` critic (the paper's prompts, the model asked to *choose an action*) be
measured here with a real model and no network, beside the grounded ``embedded`` critic that
reads the same model's hidden states. Greedy decoding; ``max_tokens`` honoured;
``response_format`` is ignored (the answer is checked by the critic as any other).
"""

from __future__ import annotations

import argparse
import json
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from olaf.critic.embedded import LanguageModel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", type=int, default=8765)
    args = parser.parse_args()
    lm = LanguageModel.get()
    torch = lm.torch

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *a) -> None:
            pass

        def do_POST(self) -> None:  # noqa: N802
            body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
            ids = lm.tokenizer.apply_chat_template(body["messages"], add_generation_prompt=True, return_tensors="pt")
            ids = ids["input_ids"] if not torch.is_tensor(ids) else ids
            with torch.inference_mode():
                out = lm.model.generate(ids, max_new_tokens=min(int(body.get("max_tokens", 64)), 256),
                                        do_sample=False, pad_token_id=lm.tokenizer.eos_token_id)
            text = lm.tokenizer.decode(out[0, ids.shape[1]:], skip_special_tokens=True)
            payload = json.dumps({"choices": [{"message": {"role": "assistant", "content": text}}],
                                  "usage": {"prompt_tokens": int(ids.shape[1]),
                                            "completion_tokens": int(out.shape[1] - ids.shape[1])}}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

    print(f"serving on http://127.0.0.1:{args.port}/v1", flush=True)
    ThreadingHTTPServer(("127.0.0.1", args.port), Handler).serve_forever()


if __name__ == "__main__":
    main()
