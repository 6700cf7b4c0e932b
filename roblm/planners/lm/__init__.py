"""The RobLM language model: tokenizer and model, training, decoding."""
