// Tool contact detection's rules alone (core::ToolContact), against a robot the test plays, in virtual time.

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/tool_contact.h"

using namespace ur_reverse_interface::core;
using namespace std::chrono_literals;

namespace
{
/// A robot that records what it was asked and refuses a send when told to.
class RecordingRobot : public ToolContactRobot
{
public:
  Status sendToolContactStart() override
  {
    calls.push_back("START");
    return refuse_sends ? Status::failure("the script command socket is not connected") : Status::success();
  }
  Status sendToolContactEnd() override
  {
    calls.push_back("END");
    return refuse_sends ? Status::failure("the script command socket is not connected") : Status::success();
  }
  void holdForToolContact(const char* reason) override
  {
    calls.push_back("hold: " + std::string(reason).substr(0, 22));
  }
  void releaseToolContactHold() override
  {
    calls.push_back("release");
  }
  std::vector<std::string> calls;
  bool refuse_sends = false;
};

class ToolContactTest : public ::testing::Test
{
protected:
  ToolContactTest()
  {
    ToolContact::Callbacks callbacks;
    callbacks.on_result = [this](ToolContactResult result, const std::string& reason) {
      results.push_back(std::string(toString(result)) + (reason.empty() ? "" : ": " + reason.substr(0, 40)));
    };
    callbacks.on_answer_due = [this](ToolContact::Clock::time_point due) { dues.push_back(due); };
    contact = std::make_unique<ToolContact>(std::chrono::milliseconds(2), 5000ms, LogHandler(), callbacks);
  }
  Status start()
  {
    return contact->start(&robot, "no robot");
  }
  Status end(bool also_in_contact = true)
  {
    return contact->end(&robot, "no robot", also_in_contact, now);
  }

  const ToolContact::Clock::time_point t0{ std::chrono::seconds(100) };
  ToolContact::Clock::time_point now = t0;
  RecordingRobot robot;
  std::vector<std::string> results;
  std::vector<ToolContact::Clock::time_point> dues;
  std::unique_ptr<ToolContact> contact;
};
}  // namespace

TEST_F(ToolContactTest, AContactHoldsMotionUntilTheDetectionIsEnded)
{
  ASSERT_TRUE(start().ok());
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
  EXPECT_EQ(results, (std::vector<std::string>{ "SUCCESS" }));
  EXPECT_FALSE(end(false).ok()) << "an action's cancel does not end a contact";
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(robot.calls, (std::vector<std::string>{ "START", "hold: the tool is in contact", "END", "release" }));
  EXPECT_TRUE(dues.empty()) << "an END in contact owes no answer";
  EXPECT_EQ(contact->counters().contacts.value(), 1u);
  EXPECT_EQ(contact->counters().refused_requests.value(), 1u);
}

TEST_F(ToolContactTest, AnEndWhileWatchingWaitsForTheRobotsAnswer)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::ENDING);
  ASSERT_EQ(dues.size(), 1u);
  EXPECT_EQ(dues[0], t0 + 5000ms);
  EXPECT_EQ(contact->answerDue(), t0 + 5000ms);
  EXPECT_FALSE(start().ok()) << "no start while the end is answered";
  contact->onResult(ToolContactResult::CANCELED, robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_FALSE(contact->answerDue());
  EXPECT_EQ(results, (std::vector<std::string>{ "CANCELED" }));
}

TEST_F(ToolContactTest, AContactJustBeforeTheEndStillHoldsMotion)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
  EXPECT_EQ(robot.calls.back(), "hold: the tool is in contact");
}

TEST_F(ToolContactTest, AnEndNotAnsweredInTimeEndsTheDetectionAndItsLateAnswerIsNotTheNextOnes)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->checkAnswer(t0 + 4999ms, &robot);
  EXPECT_EQ(contact->state(), ToolContactState::ENDING) << "not overdue yet";
  contact->checkAnswer(t0 + 5000ms, &robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0], "CANCELED: the robot did not answer the end of tool");
  EXPECT_EQ(contact->counters().ends_unconfirmed.value(), 1u);
  EXPECT_EQ(contact->counters().lost.value(), 1u);

  // A new detection; the late answer to the old END comes first and is not taken as the new one's.
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::CANCELED, robot);
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  EXPECT_EQ(results.size(), 1u);
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
}

TEST_F(ToolContactTest, ALostConnectionEndsTheDetectionWithTheReasonAndForgetsLateAnswers)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->checkAnswer(t0 + 6s, &robot);  // an answer is now owed to an abandoned END
  ASSERT_TRUE(start().ok());
  contact->lost("the robot program left the script command socket", &robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(results.back(), "CANCELED: the robot program left the script comman");
  EXPECT_EQ(robot.calls.back(), "release");
  // A new connection: its first answer is the new detection's.
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
}

TEST_F(ToolContactTest, AContactThatIsLostIsNotReportedAgain)
{
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  contact->lost("the driver stopped its servers", nullptr);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(results, (std::vector<std::string>{ "SUCCESS" })) << "its result was delivered";
  EXPECT_EQ(contact->counters().lost.value(), 0u);
}

TEST_F(ToolContactTest, RefusalsSayWhyAndSendNothing)
{
  EXPECT_EQ(contact->start(nullptr, "the servers are stopped").reason(), "the servers are stopped");
  EXPECT_FALSE(end().ok());
  EXPECT_EQ(end().reason(), "no tool contact detection to end: it is off");
  ASSERT_TRUE(start().ok());
  EXPECT_NE(start().reason().find("it is already on (WATCHING)"), std::string::npos);
  ASSERT_TRUE(end().ok());
  EXPECT_NE(end().reason().find("already ending"), std::string::npos);
  EXPECT_EQ(robot.calls, (std::vector<std::string>{ "START", "END" }));
  EXPECT_EQ(contact->counters().refused_requests.value(), 5u);
}

TEST_F(ToolContactTest, ASendThatFailsChangesNothing)
{
  robot.refuse_sends = true;
  EXPECT_FALSE(start().ok());
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  robot.refuse_sends = false;
  ASSERT_TRUE(start().ok());
  robot.refuse_sends = true;
  EXPECT_FALSE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  EXPECT_TRUE(dues.empty());
  EXPECT_EQ(contact->counters().refused_requests.value(), 2u);
}

TEST_F(ToolContactTest, AResultWhileNoDetectionIsOnIsCountedAndIgnored)
{
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_TRUE(results.empty());
  EXPECT_TRUE(robot.calls.empty());
  EXPECT_EQ(contact->counters().unexpected_results.value(), 1u);
}

TEST(ToolContact, ACb3HasNoToolContact)
{
  ToolContact contact(std::chrono::milliseconds(8), 5000ms, LogHandler(), {});
  RecordingRobot robot;
  const Status status = contact.start(&robot, "no robot");
  EXPECT_NE(status.reason().find("needs an e-Series robot"), std::string::npos) << status.reason();
  EXPECT_TRUE(robot.calls.empty());
}

TEST_F(ToolContactTest, TheConfirmationTimeoutAppliesFromTheNextEnd)
{
  contact->setConfirmationTimeout(800ms);
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->answerDue(), t0 + 800ms);
}
