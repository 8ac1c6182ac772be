//! Planning with a VLM: pre-prompts, reply parsing, compiling into the goal-check template, conversation.
