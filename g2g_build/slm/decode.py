"""Decoding: many prompts at once after shared worked examples, greedy or sampled.

The loop is written here rather than ``generate``: measured on this machine (``bench slm``,
"Decoding loops"), 96 sampled rows of orio's patterns ran 2.5x faster by this loop than by
``generate(cache=…)`` with the same shared prefixes, and 31 greedy rows 1.2x: rows sampling
one prompt share its prefill, finished rows leave the batch, and only the top k logits are
sorted. It also samples from a private generator, so threads decoding at once do not share
torch's global one.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

from g2g_build.errors import BuildError
from g2g_build.slm import load
from g2g_build.slm.prompts import SYSTEM


class Model:
    """A local causal LM on the CPU, loaded from a folder or a GGUF file (``load``)."""

    def __init__(self, path: Path | None, cache_dir: Path, dtype: str | None = None, threads: int | None = None):
        """``dtype``: bfloat16, float32, or int8, by default ``load.default_dtype()``;
        ``threads`` for torch, else ``load.free_cores()``."""
        import torch
        self.torch = torch
        torch.set_num_threads(threads or load.free_cores())
        self.dtype = dtype or load.default_dtype()
        t = time.perf_counter()
        self.id, self.tok, self.lm = load.load(path, cache_dir, self.dtype)
        self.load_s = time.perf_counter() - t
        # tokens that end a line: end of turn, end of text, or any piece with a newline
        stop = torch.zeros(max(len(self.tok), self.lm.config.vocab_size), dtype=torch.bool)
        for tok_text, i in self.tok.get_vocab().items():
            if "\n" in self.tok.convert_tokens_to_string([tok_text]):
                stop[i] = True
        for i in (self.tok.eos_token_id, self.tok.convert_tokens_to_ids("<|im_end|>")):
            if isinstance(i, int) and i >= 0:
                stop[i] = True
        self.stop = stop
        self.pad = self.tok.pad_token_id if self.tok.pad_token_id is not None else 0
        self._prefix = {}

    def _chat(self, turns: list[tuple[str, str]], user: str | None) -> str:
        """The conversation in the model's chat template (ChatML when it has none)."""
        msgs = [{"role": "system", "content": SYSTEM}]
        for u, a in turns:
            msgs += [{"role": "user", "content": u}, {"role": "assistant", "content": a}]
        if user is not None:
            msgs.append({"role": "user", "content": user})
        if getattr(self.tok, "chat_template", None):
            return self.tok.apply_chat_template(msgs, tokenize=False, add_generation_prompt=user is not None)
        text = "".join(f"<|im_start|>{m['role']}\n{m['content']}<|im_end|>\n" for m in msgs)
        return text + ("<|im_start|>assistant\n" if user is not None else "")

    def complete(self, prompts: list[str], shots: list[list[tuple[str, str]]], max_new_tokens: int,
                 temperature: float = 0.0, top_p: float = 1.0, seed: int = 0, top_k: int = 64) -> tuple[list[str], int]:
        """One completion of each user message after its own worked examples (``shots[i]``
        for ``prompts[i]``), all in one batch: greedy, or sampled (nucleus ``top_p`` of the
        ``top_k`` likeliest) at ``temperature`` from a generator seeded with ``seed``.

        The system prompt and examples (the prefix) are encoded once per set of examples and
        their KV cache shared by the rows that show them; each row is [padding][its prefix]
        [padding][its own suffix], with position ids that skip the padding, so rows with
        different examples still decode together. Returns the texts and the generated tokens.
        """
        with self.torch.inference_mode():
            prefixes, which, suffixes = self._encode(prompts, shots)
            cache, logits, mask, nxt = self._prefill(prefixes, which, suffixes)
            return self._decode(cache, logits, mask, nxt, max_new_tokens, (temperature, top_p, top_k), seed)

    def _encode(self, prompts, shots):
        """(the distinct prefixes (system prompt and examples), each prompt's prefix, each
        prompt's own tokens); a prefix's KV cache is computed once and kept."""
        prefixes, which, suffixes = [], [], []
        for prompt, examples in zip(prompts, shots):
            prefix_text = self._chat(examples, None)
            if prefix_text not in self._prefix:
                ids = self.tok(prefix_text, return_tensors="pt", add_special_tokens=False).input_ids
                self._prefix[prefix_text] = (ids.shape[1], self.lm(ids, use_cache=True, logits_to_keep=1).cache)
            if prefix_text not in prefixes:
                prefixes.append(prefix_text)
            which.append(prefixes.index(prefix_text))
            full = self._chat(examples, prompt)
            if not full.startswith(prefix_text):
                raise BuildError("the model's chat template does not extend its prefix (a prompt cannot be cached)")
            suffixes.append(self.tok(full[len(prefix_text):], add_special_tokens=False).input_ids)
        return prefixes, which, suffixes
    def prefix_cache(self, prefixes, rows):
        """One KV cache of ``rows`` (each an index into ``prefixes``), every prefix's cache
        left-padded to the longest; and each prefix's length."""
        torch = self.torch
        lens = [self._prefix[t][0] for t in prefixes]
        p_max, pick = max(lens), torch.tensor(rows)
        cache = copy.deepcopy(self._prefix[prefixes[0]][1])
        for layer, *parts in zip(cache.layers, *(self._prefix[t][1].layers for t in prefixes)):
            for attr in ("keys", "values"):
                padded = [torch.nn.functional.pad(getattr(x, attr), (0, 0, p_max - n, 0)) for x, n in zip(parts, lens)]
                setattr(layer, attr, torch.cat(padded).index_select(0, pick))
        return cache, lens

    def _prefill(self, prefixes, which, suffixes):
        """The prompts' own tokens after their prefixes' caches, one row per distinct prompt
        (the samples of one pattern are copies of its cache until they diverge). Returns, one
        row a prompt, the cache, the next token's logits, the attention mask and the next
        positions."""
        torch = self.torch
        uniq = {}
        row_of = torch.tensor([uniq.setdefault((w, tuple(x)), len(uniq)) for w, x in zip(which, suffixes)])
        cache, lens = self.prefix_cache(prefixes, [w for w, _ in uniq])
        p_max, u = max(lens), len(uniq)
        width = max(len(x) for _, x in uniq)
        ids = torch.full((u, width), self.pad, dtype=torch.long)
        mask = torch.zeros((u, p_max + width), dtype=torch.long)
        pos = torch.zeros((u, width), dtype=torch.long)
        for i, (w, x) in enumerate(uniq):
            p_len = lens[w]
            ids[i, width - len(x):] = torch.tensor(x)
            mask[i, p_max - p_len:p_max] = 1
            mask[i, p_max + width - len(x):] = 1
            pos[i, width - len(x):] = torch.arange(p_len, p_len + len(x))
        # logits only for the last position: the vocabulary projection of every prompt
        # token was most of the prompt's cost
        threads = torch.get_num_threads()
        torch.set_num_threads(1)         # a few rows of prompt: on more threads its sums (and so
        try:                             # the text) changed with the thread count
            out = self.lm(input_ids=ids, attention_mask=mask, position_ids=pos, cache=cache, use_cache=True,
                          logits_to_keep=1)
        finally:
            torch.set_num_threads(threads)
        out.cache.batch_select_indices(row_of)
        return out.cache, out.logits[row_of, -1, :], mask[row_of], pos[row_of, -1] + 1

    def _decode(self, cache, logits, mask, nxt, max_new_tokens, sampling, seed):
        """Up to ``max_new_tokens`` tokens a row after the prefill, by ``sampling``
        (temperature, top_p, top_k); finished rows leave the batch a quarter at a time.
        Returns the texts and the tokens generated."""
        torch = self.torch
        b = len(nxt)
        gen = [[] for _ in range(b)]
        rows = torch.arange(b)                 # original row of each batch row
        done = torch.zeros(b, dtype=torch.bool)
        produced = 0
        full = torch.cat([mask, torch.ones((b, max_new_tokens), dtype=torch.long)], dim=1)
        used = mask.shape[1]
        rng = torch.Generator().manual_seed(seed)
        for _ in range(max_new_tokens):
            tokens = self._next(logits.float(), *sampling, rng)
            done = done | self.stop[tokens]
            for r, t in zip(rows[~done].tolist(), tokens[~done].tolist()):
                gen[r].append(t)
            produced += int((~done).sum())
            if done.all():
                break
            if done.sum() * 4 >= len(done):
                idx = (~done).nonzero().squeeze(1)
                cache.batch_select_indices(idx)
                tokens, full, nxt, rows, done = tokens[idx], full[idx], nxt[idx], rows[idx], done[idx]
            used += 1
            out = self.lm(input_ids=tokens[:, None], attention_mask=full[:, :used], position_ids=nxt[:, None],
                          cache=cache, use_cache=True)
            cache, logits = out.cache, out.logits[:, -1, :]
            nxt = nxt + 1
        return [self.tok.decode(g) for g in gen], produced

    def _next(self, logits, temperature, top_p, top_k, rng):
        """Greedy, or a sample from the ``top_k`` likeliest tokens cut to the nucleus
        ``top_p`` (sorting and sampling the whole vocabulary was half of the decoding time)."""
        if temperature <= 0:
            return logits.argmax(-1)
        top, order = logits.topk(top_k, dim=-1)              # sorted, likeliest first
        probs = self.torch.softmax(top / temperature, dim=-1)
        probs[probs.cumsum(-1) - probs > top_p] = 0                        # keep the smallest set reaching top_p
        pick = self.torch.multinomial(probs, 1, generator=rng).squeeze(1)
        return order.gather(1, pick[:, None]).squeeze(1)
