// The registry of committed models: (cell, precision) -> the right header,
// and --precision parsing.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "armloop/learned/model_registry.hpp"

namespace armloop::learned {
namespace {

TEST(ModelRegistry, MapsCellAndPrecisionToTheirHeader) {
  EXPECT_STREQ(f32_model(Cell::kLstm).name, "twolink_lstm_f32");
  EXPECT_STREQ(f32_model(Cell::kGru).name, "twolink_gru_f32");
  EXPECT_STREQ(s8_model(Cell::kLstm).name, "twolink_lstm_s8");
  EXPECT_STREQ(s8_model(Cell::kGru).name, "twolink_gru_s8");
  EXPECT_EQ(f32_model(Cell::kLstm).cell, ARMLOOP_NN_CELL_LSTM);
  EXPECT_EQ(s8_model(Cell::kGru).cell, ARMLOOP_NN_CELL_GRU);
  for (Cell cell : {Cell::kLstm, Cell::kGru}) {
    EXPECT_EQ(armloop_nn_rnn_f32_validate(&f32_model(cell)), ARMLOOP_NN_OK);
    EXPECT_EQ(armloop_nn_rnn_s8_validate(&s8_model(cell)), ARMLOOP_NN_OK);
    EXPECT_EQ(f32_model(cell).input_size, 6);
    EXPECT_EQ(f32_model(cell).output_size, 2);
  }
}

TEST(ModelRegistry, MakeNetGivesTheNetOfThatModel) {
  EXPECT_EQ(make_net(Cell::kGru, Precision::kS8)->name(), "twolink_gru_s8");
  EXPECT_EQ(make_net(Cell::kLstm, Precision::kF32)->name(), "twolink_lstm_f32");
}

TEST(ModelRegistry, ParsesPrecisionAndNamesBadValues) {
  EXPECT_EQ(parse_precision("f32"), Precision::kF32);
  EXPECT_EQ(parse_precision("s8"), Precision::kS8);
  EXPECT_STREQ(to_string(Precision::kS8), "s8");
  EXPECT_STREQ(to_string(Cell::kGru), "gru");
  try {
    parse_precision("int8");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--precision"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'int8'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace armloop::learned
