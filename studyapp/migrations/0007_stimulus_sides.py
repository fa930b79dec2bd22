from django.db import migrations, models


class Migration(migrations.Migration):

    dependencies = [
        ('studyapp', '0006_participant_path'),
    ]

    operations = [
        migrations.AddField(
            model_name='stimulus',
            name='sides',
            field=models.JSONField(blank=True, default=dict, help_text="Per side (left, right): the condition shown there and the renderer's figures for it (frames, hand_outside_frames, finger_snaps, frames at each joint limit), as the manifest has them."),
        ),
    ]
