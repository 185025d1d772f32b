// prompt → hairstyle files with haar's public API: the installed default model, the shipped head.
//   prompt_to_hair "long wavy hair with curtain bangs" out/hair [STRANDS]
#include <haar/haar.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s PROMPT OUT_STEM [STRANDS]   (haar %s)\n", argv[0], haar::version().c_str());
    return 2;
  }
  try {
    haar::Generator generator;  // GeneratorOptions: model_dir, head_obj, device ("auto"), threads, precision
    haar::SampleOptions options;
    options.seed = 1;  // the same seed gives the same hairstyle
    options.steps = 20;
    if (argc > 3) options.strands = std::stoll(argv[3]);
    const haar::Hairstyle hair = generator.sample(argv[1], 1, options).front();
    for (const auto& file : hair.save(argv[2], {"data", "usda", "png"})) std::printf("wrote %s\n", file.c_str());
    std::printf("%lld strands on %s\n", static_cast<long long>(hair.num_strands()), generator.device().c_str());
    return 0;
  } catch (const std::exception& e) {  // haar::Error is one: a one-line message naming what is wrong
    std::fprintf(stderr, "prompt_to_hair: %s\n", e.what());
    return 1;
  }
}
